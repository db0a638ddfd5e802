"""The reference optimum: the best open-loop 0-10 kV voltage sequence found, with full knowledge of
the plant, for a paper task and evaluation plant, and its true-displacement e_rms: an upper bound
on the floor (the least e_rms any voltage sequence reaches), not the floor itself.

A DIAGNOSTIC, not an agent: it reads the evaluation plant's hidden configuration (made exactly as
:func:`dea_gym.evaluation.run_episode` makes it for the cell's seed), its disturbance included. It
generalises ``scripts/sine_floor.py`` (a dense Gauss-Newton over the whole 2 s sine) to the 5-8 s
tasks by a receding horizon (:class:`OracleSettings`):

- the variable is the squared voltage per period, in kV^2, bounded to the amplifier's range;
- from the plant's state at period ``k`` it optimises the next ``window`` periods: Gauss-Newton, the
  Jacobian by forward differences, every column simulated in one batch of the true plant started
  from that state, each step a bounded linear least squares (``scipy.optimize.lsq_linear``) halved
  until the true cost of the window falls;
- it keeps the first ``commit`` periods, advances the plant over them, and moves on;
- it starts from Eq. (2) of the true membrane with its Maxwell branches
  (:func:`dea_gym.physics.feedforward.visco_voltages`, amplifier lag not inverted);
- the DAC is off while optimising (its steps would drown the differences) and the optimum is
  replayed through ``run_episode`` on the plant as the benchmark runs it, whose e_rms is stored.

The plant is deterministic and its sensor only reads it, so whatever an agent does, closed loop or
not, its true displacement is that of some voltage sequence. The stored e_rms is one such
sequence's: an achievable value, an upper bound of the true floor (a receding horizon and a local
optimiser need not find the global optimum), which an agent beats only where this optimiser
stopped short.

:class:`OptimumStore` keeps one entry per task x profile x plant index in a JSON file (by default
``results/oracle/optimum.json``, :data:`DEFAULT_STORE`) with the sha256 of the twin data the plant
was made from, the control period and the settings; an entry counts only while all three match, so
a changed twin is recomputed. ``dea-gym oracle`` fills it; ``dea-gym benchmark`` reuses it and
names the command that computes what is missing.
"""

from __future__ import annotations

import fcntl
import json
import math
import os
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
from scipy.optimize import lsq_linear

from dea_gym.agents import Agent, AgentContext
from dea_gym.benchmark.grid import BenchmarkSpec, Cell
from dea_gym.benchmark.store import atomic_write
from dea_gym.cache import default_oracle_store
from dea_gym.envs.dea_actuator import DEAActuatorEnv
from dea_gym.evaluation import run_episode
from dea_gym.physics import jit
from dea_gym.physics.feedforward import visco_voltages
from dea_gym.physics.params import check_integer
from dea_gym.plant import DISTURBED, OUT_OF_DISTRIBUTION, TWIN_MEMBERS, Plant, PlantConfig, twin_data_sha256
from dea_gym.tasks import PAPER_TASKS, Trajectory

UM = 1e-6
KV2 = 1e6
"""The optimisation variable's unit, V^2 (kV^2)."""
STEP_KV2 = 1e-2
"""Forward-difference step of the Jacobian, kV^2."""
ORACLE = "oracle"
"""The agent name of the oracle's cells (:class:`dea_gym.benchmark.grid.Cell`) and its rows."""
DEFAULT_STORE = default_oracle_store()
"""Where the benchmark and ``dea-gym oracle`` keep the optimum (:func:`dea_gym.cache.default_oracle_store`):
``results/oracle/optimum.json`` of the working directory or of the source checkout, else the cache
folder's, so ranking an agent from any folder reuses the optimum computed once."""


@dataclass(frozen=True)
class OracleSettings:
    """The receding horizon: ``window`` periods optimised at a time, the first ``commit`` of them
    kept, ``iterations`` Gauss-Newton iterations at most per window."""

    window: int = 300
    commit: int = 150
    iterations: int = 6

    def __post_init__(self) -> None:
        for name in ("window", "commit", "iterations"):
            check_integer(f"OracleSettings.{name}", getattr(self, name), 1, 10_000)
        if self.commit > self.window:
            raise ValueError(f"OracleSettings.commit must be <= window ({self.window}); got {self.commit}")


class Replay(Agent):
    """Plays back a fixed voltage sequence (V, one per period), so that the benchmark's own metrics
    score it."""

    name = "replay"

    def __init__(self, voltages: np.ndarray) -> None:
        super().__init__()
        self.voltages = np.asarray(voltages, dtype=float)

    def reset(self, task: Trajectory, context: AgentContext) -> None:
        self._context, self._k = context, 0

    def act(self, obs: np.ndarray) -> np.ndarray:
        v = self.voltages[min(self._k, len(self.voltages) - 1)]
        self._k += 1
        return np.array([self._context.voltage_to_action(float(v))], dtype=np.float32)


def evaluation_plant(cell: Cell) -> PlantConfig:
    """The hidden configuration of the cell's evaluation plant, made as ``run_episode`` makes it."""
    env = DEAActuatorEnv(task=cell.task, plant=cell.profile, randomize=cell.randomize, dt=cell.dt)
    env.reset(seed=cell.seed)
    return env.plant.config


@dataclass(frozen=True)
class Start:
    """Where a window starts: a one-plant state, the amplifier's output (V) and the periods since
    the reset (the disturbance's clock)."""

    state: tuple[float, ...]
    voltage: float
    elapsed: int

    @classmethod
    def of(cls, plant: Plant) -> Start:
        return cls(tuple(plant.state), float(plant.voltage), int(plant.elapsed))


def run_from(config: PlantConfig, start: Start, w: np.ndarray, dt: float) -> np.ndarray:
    """True displacement (m) after each period of the columns of ``w`` (kV^2, shape ``(periods,
    members)``), every member started from ``start``."""
    plant = Plant(config.batch(w.shape[1]))
    plant.state[:] = np.array(start.state)[:, None]
    plant.voltage = np.full(w.shape[1], start.voltage)
    plant.elapsed[:] = start.elapsed
    return plant.run(np.sqrt(w * KV2), dt)[0]


def optimise_window(
    config: PlantConfig, start: Start, target: np.ndarray, w: np.ndarray, dt: float, iterations: int
) -> np.ndarray:
    """Gauss-Newton on the squared voltages ``w`` (kV^2) of one window from ``start`` towards
    ``target`` (µm, one per period) (module doc)."""
    w_max = (config.amplifier.v_max / 1e3) ** 2

    def cost(w_: np.ndarray) -> float:
        return float(np.sum((run_from(config, start, w_[:, None], dt)[:, 0] / UM - target) ** 2))

    current = cost(w)
    for _ in range(iterations):
        n = len(w)
        perturbed = np.repeat(w[:, None], n + 1, axis=1)
        perturbed[np.arange(n), np.arange(n)] += STEP_KV2
        x = run_from(config, start, perturbed, dt) / UM
        jac = (x[:, :-1] - x[:, -1:]) / STEP_KV2
        step = lsq_linear(jac, target - x[:, -1], bounds=(-w, w_max - w), method="bvls", max_iter=200).x
        for _ in range(12):
            trial = np.clip(w + step, 0.0, w_max)
            new = cost(trial)
            if new < current:
                break
            step = 0.5 * step
        else:
            break
        gain, current, w = current - new, new, trial
        if gain < 1e-4 * current:
            break
    return w


def optimum_voltages(config: PlantConfig, task: Trajectory, dt: float, settings: OracleSettings) -> np.ndarray:
    """The receding-horizon optimum's voltages (V, one per period) for ``task`` on ``config``."""
    smooth = replace(config, dac=None)
    n = task.steps(dt)
    target = task.position((np.arange(n) + 1) * dt) / UM
    w_max = (config.amplifier.v_max / 1e3) ** 2
    start_volts, _ = visco_voltages(task, dt, n, config.membrane)
    w = np.minimum((start_volts / 1e3) ** 2, w_max)
    plant = Plant(smooth)
    for k in range(0, n, settings.commit):
        end = min(n, k + settings.window)
        w[k:end] = optimise_window(smooth, Start.of(plant), target[k:end], w[k:end], dt, settings.iterations)
        for j in range(k, min(n, k + settings.commit)):
            plant.step(float(np.sqrt(w[j] * KV2)), dt)
    return np.sqrt(w * KV2)


def profile_data_sha256(profile: str) -> str:
    """sha256 of the twin data ``profile`` is made from (:func:`dea_gym.plant.twin_data_sha256`):
    its own for a twin, the ``twin``'s for the out-of-distribution and disturbed plants, ``"none"``
    for the paper's ``nominal``."""
    if profile in TWIN_MEMBERS:
        return twin_data_sha256(profile)
    if profile in OUT_OF_DISTRIBUTION or profile in DISTURBED:
        return twin_data_sha256("twin")
    return "none"


def entry_key(cell: Cell) -> str:
    """The store's key of a cell: ``task/profile/plant index``."""
    return f"{cell.task}/{cell.profile}/{cell.plant_index}"


def compute_optimum(cell: Cell, settings: OracleSettings = OracleSettings()) -> dict[str, Any]:
    """The reference optimum of ``cell`` (its agent is ignored) as a store entry: the e_rms (µm) of the
    optimum replayed through ``run_episode``, its failure, the seconds it took and what it depends
    on (twin data, control period, settings)."""
    began = time.perf_counter()
    with jit.one_thread():
        volts = optimum_voltages(evaluation_plant(cell), PAPER_TASKS[cell.task], cell.dt, settings)
    metrics = run_episode(
        Replay(volts), cell.task, plant=cell.profile, dt=cell.dt, seed=cell.seed, randomize=cell.randomize
    ).metrics
    return {
        "task": cell.task,
        "profile": cell.profile,
        "plant": cell.plant_index,
        "seed": cell.seed,
        "e_rms": metrics["e_rms"],
        "failure": metrics["failure"],
        "seconds": time.perf_counter() - began,
        "twin_data_sha256": profile_data_sha256(cell.profile),
        "dt": cell.dt,
        **asdict(settings),
    }


CONVERGENCE_TOLERANCE = 0.01
"""How far (relative) doubling the window, the commit and the iterations may move an entry for it to
count as converged."""
CONVERGENCE_SAMPLE_SEED = 20_261_223
"""The seed of the random sample of entries whose convergence is checked (``dea-gym oracle --check N``)."""


def doubled(settings: OracleSettings) -> OracleSettings:
    """``settings`` with the window, the commit and the iterations doubled: the convergence check's."""
    return OracleSettings(2 * settings.window, 2 * settings.commit, 2 * settings.iterations)


def convergence(cell: Cell, entry: dict[str, Any], settings: OracleSettings) -> dict[str, Any]:
    """The convergence check of ``entry`` (the optimum of ``cell`` with ``settings``): the optimum
    found again with :func:`doubled` settings, and how far that moves it, ``change`` = (e_rms with
    doubled settings - e_rms) / e_rms (negative: the longer search found better); ``converged`` if
    ``|change| <= CONVERGENCE_TOLERANCE``."""
    again = compute_optimum(cell, doubled(settings))
    change = (again["e_rms"] - entry["e_rms"]) / entry["e_rms"]
    return {
        **{k: again[k] for k in ("window", "commit", "iterations", "e_rms", "failure", "seconds")},
        "change": change,
        "converged": again["failure"] is None and abs(change) <= CONVERGENCE_TOLERANCE,
    }


def convergence_sample(cells: list[Cell], n: int) -> list[Cell]:
    """``n`` of ``cells`` drawn at random (seed :data:`CONVERGENCE_SAMPLE_SEED`), in their order: the
    same sample for the same cells."""
    rng = np.random.default_rng(CONVERGENCE_SAMPLE_SEED)
    chosen = sorted(rng.choice(len(cells), size=min(n, len(cells)), replace=False))
    return [cells[i] for i in chosen]


class OptimumStore:
    """The optimum entries of one JSON file (module doc), as computed with ``settings``. Each
    :meth:`put` takes the store's lock (``flock`` on its folder), rereads the file and replaces it
    atomically, so runs that share it keep each other's entries and an interrupted run keeps every
    finished one; it also removes the temporary files an interrupted write left."""

    REQUIRED = {"e_rms": (int, float), "failure": (str, type(None))}
    """What every entry must hold for :func:`optima` to read it, and of which types."""

    def __init__(self, path: str | Path = DEFAULT_STORE, settings: OracleSettings | None = None) -> None:
        self.path = Path(path)
        self.settings = settings or OracleSettings()

    def entries(self) -> dict[str, dict[str, Any]]:
        """Every entry in the file (none if there is no file); a file that is not a JSON object of
        entries, or an entry without a number ``e_rms`` and a ``failure`` (text or null), raises
        ``ValueError`` naming the file and the entry."""
        if not self.path.is_file():
            return {}
        try:
            data = json.loads(self.path.read_text())
        except (json.JSONDecodeError, UnicodeDecodeError, RecursionError) as e:
            raise ValueError(
                f"reference optimum file {self.path} is corrupt ({e}); move it away to recompute the optimum"
            ) from None
        if not isinstance(data, dict) or not all(isinstance(v, dict) for v in data.values()):
            raise ValueError(f"reference optimum file {self.path} must hold a JSON object of entries; move it away")
        for key, entry in data.items():
            for field, types in self.REQUIRED.items():
                value = entry.get(field, ...)
                if isinstance(value, bool) or not isinstance(value, types):
                    raise ValueError(
                        f"reference optimum file {self.path}: entry {key!r:.60} has {field} "
                        f"{'nothing' if value is ... else json.dumps(value)[:40]}, "
                        f"must be {' or '.join('null' if t is type(None) else t.__name__ for t in types)}; "
                        "move the file away to recompute the optimum"
                    )
        return data

    def get(self, cell: Cell, entries: dict[str, dict[str, Any]] | None = None) -> dict[str, Any] | None:
        """The entry of ``cell`` if it was computed on today's twin data at the cell's control
        period with the store's settings and, for a randomised plant, on the cell's seed (which
        draws the plant; a calibrated instance's optimum is its true displacement, which the seed's
        sensor noise does not touch), else ``None``."""
        entry = (self.entries() if entries is None else entries).get(entry_key(cell))
        wanted = {"twin_data_sha256": profile_data_sha256(cell.profile), "dt": cell.dt, **asdict(self.settings)}
        if cell.randomize:
            wanted["seed"] = cell.seed
        if entry is None or any(entry.get(k) != v for k, v in wanted.items()):
            return None
        return entry

    def put(self, cell: Cell, entry: dict[str, Any]) -> None:
        """Add (or replace) the entry of ``cell``, under the store's lock."""
        self._update(cell, lambda old: entry)

    def put_convergence(self, cell: Cell, check: dict[str, Any]) -> None:
        """Record the convergence check ``check`` (:func:`convergence`) in the entry of ``cell``."""
        self._update(cell, lambda old: old | {"convergence": check})

    def _update(self, cell: Cell, new: Callable[[dict[str, Any] | None], dict[str, Any]]) -> None:
        """Replace the entry of ``cell`` by ``new(its entry now)``, under the store's lock."""
        self.path.parent.mkdir(parents=True, exist_ok=True)
        folder = os.open(self.path.parent, os.O_RDONLY)
        try:
            fcntl.flock(folder, fcntl.LOCK_EX)  # waits while another run writes (milliseconds)
            for leftover in self.path.parent.glob(f".{self.path.name}.*.tmp"):  # no writer is mid-write now
                leftover.unlink(missing_ok=True)
            entries = self.entries()
            entries[entry_key(cell)] = new(entries.get(entry_key(cell)))
            atomic_write(self.path, (json.dumps(dict(sorted(entries.items())), indent=1) + "\n").encode())
        finally:
            os.close(folder)  # releases the lock


def oracle_cells(spec: BenchmarkSpec) -> list[Cell]:
    """The oracle's cells of the grid ``spec``: one per task x evaluation plant (its agents and the
    noise realisations aside)."""
    return [
        Cell(ORACLE, task, profile, i, spec.dt, split=spec.split)
        for task in spec.tasks
        for profile in spec.profiles
        for i in range(spec.plants + 1)
    ]


def oracle_command(spec: BenchmarkSpec, store: OptimumStore) -> str:
    """The ``dea-gym oracle`` command that computes the optimum of the grid ``spec`` into ``store``."""
    settings = store.settings
    return (
        f"dea-gym oracle --tasks {','.join(spec.tasks)} --plants {spec.plants} --plant {','.join(spec.profiles)} "
        f"--dt {spec.dt * 1e3:g} --window {settings.window} --commit {settings.commit} "
        f"--iterations {settings.iterations} --store {store.path}"
    )


def optima(
    spec: BenchmarkSpec,
    store: OptimumStore,
    say: Callable[[str], None],
    compute: bool = True,
    workers: int | None = None,
    executor: str = "process",
) -> dict[tuple[str, str, int], float]:
    """The optimum e_rms (µm) of the task x evaluation plants of ``spec`` that have one, keyed by
    ``(task, profile, plant index)``: the stored ones and, with ``compute``, the missing ones
    computed with the store's settings (:func:`compute_optimum`) and stored with the command that
    computes them (:func:`oracle_command`); without it the missing ones are reported with that
    command and left out. An optimum whose replay failed is NaN.

    The missing entries are computed ``workers`` at a time on ``executor``
    (:func:`dea_gym.benchmark.executors.run_jobs`; default: all cores), each on one thread
    (:func:`dea_gym.physics.jit.one_thread`), and stored as each finishes: an interrupted run keeps them."""
    from dea_gym.benchmark.executors import run_jobs

    wanted = oracle_cells(spec)
    entries = store.entries()
    found = {c: store.get(c, entries) for c in wanted}
    todo = [c for c, e in found.items() if e is None]
    command = oracle_command(spec, store)
    if todo and not compute:
        say(
            f"reference optimum: {len(todo)} of {len(wanted)} task x plant entries are not in {store.path}; the "
            f"leaderboard compares with the optimum on the others (`{command}` computes them, ~1 min each)"
        )
        todo = []
    elif todo:
        say(f"reference optimum: computing {len(todo)} of {len(wanted)} task x plant entries into {store.path}")
    for (cell, _), entry in run_jobs([(c, store.settings) for c in todo], executor, workers, None, _optimum_job):
        entry = entry | {"command": command}
        store.put(cell, entry)
        found[cell] = entry
        say(f"reference optimum {entry_key(cell)}: e_rms {entry['e_rms']:.3f} um ({entry['seconds']:.0f} s)")
    return {
        (c.task, c.profile, c.plant_index): math.nan if e["failure"] is not None else float(e["e_rms"])
        for c, e in found.items()
        if e is not None
    }


def _optimum_job(job: tuple[Cell, OracleSettings]) -> dict[str, Any]:
    return compute_optimum(*job)


def check_convergence(
    spec: BenchmarkSpec,
    store: OptimumStore,
    n: int,
    say: Callable[[str], None],
    workers: int | None = None,
    executor: str = "process",
) -> dict[str, dict[str, Any]]:
    """Check the convergence (:func:`convergence`) of a random sample of ``n`` of the entries of
    ``spec``'s cells that ``store`` holds (:func:`convergence_sample`; those already checked with
    these settings are kept), ``workers`` at a time on ``executor``, each recorded in its entry
    as it finishes; return the sample's checks by entry key."""
    from dea_gym.benchmark.executors import run_jobs

    entries = store.entries()
    held = [c for c in oracle_cells(spec) if store.get(c, entries) is not None]
    sample = convergence_sample(held, n)
    wanted = asdict(doubled(store.settings))
    todo = [
        c for c in sample if any(entries[entry_key(c)].get("convergence", {}).get(k) != v for k, v in wanted.items())
    ]
    say(f"reference optimum: checking the convergence of {len(todo)} of a sample of {len(sample)} entries")
    jobs = [(c, entries[entry_key(c)], store.settings) for c in todo]
    for (cell, _, _), check in run_jobs(jobs, executor, workers, None, _convergence_job):
        store.put_convergence(cell, check)
        say(f"reference optimum {entry_key(cell)}: doubled settings move it by {100 * check['change']:+.2f} %")
    entries = store.entries()
    return {entry_key(c): entries[entry_key(c)]["convergence"] for c in sample}


def _convergence_job(job: tuple[Cell, dict[str, Any], OracleSettings]) -> dict[str, Any]:
    return convergence(*job)
