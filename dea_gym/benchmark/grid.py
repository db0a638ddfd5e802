"""The benchmark grid: every agent x paper task x evaluation plant, and the work of one cell.

A :class:`Cell` is self-contained: the agent's spec (a name or an import path ``module:factory``,
:mod:`dea_gym.agents.registry`), the task's name, the plant profile, the evaluation plant's index
and the control period fix everything about it (the agent is made fresh from its spec, the plant
and its sensor noise come from its seed, :mod:`dea_gym.seeds`), so every executor
gives the same numbers.
"""

from __future__ import annotations

import hashlib
import re
import sys
import time
from collections.abc import Iterable, Sequence
from dataclasses import asdict, dataclass
from functools import lru_cache, partial
from importlib import import_module, metadata
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from dea_gym.agents.batch import agent_batch
from dea_gym.agents.registry import (
    AgentSpecError,
    agent_factory,
    agent_module,
    agent_names,
    builtin_packages,
    make_agent,
    module_fingerprint,
    module_root,
)
from dea_gym.envs.dea_actuator import check_dt
from dea_gym.physics.params import check_integer
from dea_gym.plant import DISTURBED, OUT_OF_DISTRIBUTION, PROFILES, TWIN_MEMBERS, get_profile, is_profile_file
from dea_gym.plant.profile_file import SUFFIX
from dea_gym.seeds import MAX_PLANTS, MAX_REALISATIONS, SPLITS, episode_seed
from dea_gym.tasks import PAPER_TASKS

if TYPE_CHECKING:
    from dea_gym.agents import Agent
    from dea_gym.evaluation import Episode

DEFAULT_PLANTS = 10
"""Randomised test plants of the in-distribution track per plant profile and task, besides its
calibrated instance: each a draw of its own (:func:`dea_gym.seeds.test_seed`)."""
DEFAULT_REALISATIONS = 3
"""Noise realisations of each calibrated instance per task on the in-distribution track: with
:data:`DEFAULT_PLANTS`, 13 episodes per profile and task, 234 per agent on the three twins."""

VERSIONED_PACKAGES = ("dea-gym", "numpy", "scipy", "gymnasium", "matplotlib", "torch", "stable-baselines3", "ray")
"""Libraries whose versions each cell records (those installed)."""


def default_profiles() -> tuple[str, ...]:
    """The leaderboard's plant profiles: the ensemble of calibrated twins
    (:data:`dea_gym.plant.TWIN_MEMBERS`, ``twin`` first) where it exists, else ``("nominal",)``."""
    return tuple(m for m in TWIN_MEMBERS if m in PROFILES) or ("nominal",)


TRACKS = ("in-distribution", "out-of-distribution", "disturbance")
"""The benchmark's tracks: today's plants (the twins and randomised draws from the training ranges),
plants beyond those ranges (:data:`dea_gym.plant.OUT_OF_DISTRIBUTION` and Eq. (1) itself), and the
twin disturbed during the episode (:data:`dea_gym.plant.DISTURBED`)."""


def track_profiles(track: str) -> tuple[str, ...]:
    """The plant profiles of ``track`` (one of :data:`TRACKS`)."""
    if track == "in-distribution":
        return default_profiles()
    if track == "out-of-distribution":
        return ("nominal", *(n for n in OUT_OF_DISTRIBUTION if n in PROFILES))
    if track == "disturbance":
        return tuple(n for n in DISTURBED if n in PROFILES)
    raise ValueError(f"track must be one of {list(TRACKS)}; got {track!r}")


def track_folder(out: Path, track: str) -> Path:
    """Where ``dea-gym benchmark --out OUT`` writes ``track``'s leaderboard: ``OUT`` itself for the
    first of :data:`TRACKS`, ``OUT/<track>`` for the others."""
    return out if track == TRACKS[0] else out / track


def track_plants(track: str) -> int:
    """Randomised test plants per profile and task of ``track``: :data:`DEFAULT_PLANTS` in
    distribution; none on the others, whose plants are each named, fixed instances."""
    return DEFAULT_PLANTS if track == "in-distribution" else 0


def track_realisations(track: str) -> int:
    """Noise realisations of each calibrated instance of ``track``: :data:`DEFAULT_REALISATIONS` in
    distribution; one on the others (each named instance is one episode per task)."""
    return DEFAULT_REALISATIONS if track == "in-distribution" else 1


def names_from(arg: str | Sequence[str], choices: Iterable[str], option: str, profile_files: bool = False) -> list[str]:
    """Names from ``arg`` (``"all"``, a comma list or a sequence), checked against ``choices`` (with
    ``profile_files``, paths of profile files pass too; ``"all"`` is ``choices``)."""
    choices = list(choices)
    names = choices if arg == "all" else [n.strip() for n in arg.split(",")] if isinstance(arg, str) else list(arg)
    unknown = [n for n in names if n not in choices and not (profile_files and is_profile_file(n))]
    if unknown or not names:
        files = f" or paths of profile files ({SUFFIX})" if profile_files else ""
        raise ValueError(f"{option} must be 'all' or a comma list of {choices}{files}; got {arg!r}")
    return list(dict.fromkeys(names))


def profile_names(arg: str | Sequence[str], option: str) -> list[str]:
    """Plant profiles from ``arg`` (``"all"``: :data:`dea_gym.plant.PROFILES`; a comma list or a
    sequence): profile names, or paths of profile files (each read here, so a bad one stops the
    command before any work, naming the file)."""
    names = names_from(arg, PROFILES, option, profile_files=True)
    for name in names:
        get_profile(name)
    return names


def select_agents(arg: str | Sequence[str]) -> list[str]:
    """Agent specs from ``arg`` (a comma list or a sequence of agent names, import paths
    ``module:factory`` and ``"all"``, every named agent: :func:`dea_gym.agents.agent_names`; so
    ``"all,mymod:factory"`` is the full board and yours), each checked to name a factory (its
    module imported, the factory not called)."""
    given = [n.strip() for n in arg.split(",")] if isinstance(arg, str) else list(arg)
    specs = [spec for n in given for spec in (agent_names() if n == "all" else [n])]
    if not specs or not all(specs):
        raise AgentSpecError(
            f"agents must be 'all' or a comma list of agent names {agent_names()} and import paths 'module:factory'; "
            f"got {arg!r}"
        )
    for spec in specs:
        agent_factory(spec)
    return list(dict.fromkeys(specs))


@dataclass(frozen=True)
class Cell:
    """One episode of the benchmark: agent ``agent`` (its spec) on ``task`` on plant ``plant_index``
    of ``profile`` (0: its calibrated instance, ``i > 0``: its ``i``-th randomised draw) in noise
    realisation ``realisation``, at control period ``dt``, with a seed of the set ``split``
    (``"test"``, the leaderboard's, or ``"validation"``, the selection grid's: :mod:`dea_gym.seeds`)."""

    agent: str
    task: str
    profile: str
    plant_index: int
    dt: float
    realisation: int = 0
    split: str = "test"

    @property
    def seed(self) -> int:
        """The env's reset seed (plant draw and sensor noise): :func:`dea_gym.seeds.episode_seed`."""
        return episode_seed(self.split, self.profile, self.task, self.plant_index, self.realisation)

    @property
    def randomize(self) -> bool:
        """Plant 0 is the profile's calibrated instance; the others are randomised draws around it."""
        return self.plant_index > 0

    @property
    def episode(self) -> tuple[str, int, int]:
        """``(profile, plant_index, realisation)``: which episode of a task the cell is."""
        return (self.profile, self.plant_index, self.realisation)

    @property
    def key(self) -> str:
        """A file-name-safe identifier."""
        name = f"{self.agent}__{self.task}__{self.profile}__plant{self.plant_index}"
        name += f"__noise{self.realisation}" if self.realisation else ""
        name += "" if self.split == "test" else f"__{self.split}"
        return re.sub(r"[^A-Za-z0-9.+-]", "_", name)

    def describe(self) -> dict[str, Any]:
        """Everything that defines the cell (stored with its result and checked on resume)."""
        return asdict(self) | {"seed": self.seed, "randomize": self.randomize}


@dataclass(frozen=True)
class BenchmarkSpec:
    """The grid: ``agents`` x ``tasks`` x, for each plant profile of ``profiles``, ``realisations``
    episodes of its calibrated instance (each its own sensor noise) and ``plants`` randomised
    instances, at control period ``dt`` (s), with the seeds of ``split`` (``"test"``: the
    leaderboard's; ``"validation"``: the selection grid, :mod:`dea_gym.seeds`). ``agents``, ``tasks``
    and ``profiles`` may be given as ``"all"``, a comma list or a sequence; agents are names or
    import paths ``module:factory`` (:func:`select_agents`), tasks names of
    ``dea_gym.tasks.PAPER_TASKS``, profiles names of ``dea_gym.plant.PROFILES``; all are stored as
    tuples."""

    agents: tuple[str, ...]
    tasks: tuple[str, ...]
    plants: int = DEFAULT_PLANTS
    profiles: tuple[str, ...] = ("nominal",)
    dt: float = 1e-3
    realisations: int = 1
    split: str = "test"

    def __post_init__(self) -> None:
        object.__setattr__(self, "agents", tuple(select_agents(self.agents)))
        object.__setattr__(self, "tasks", tuple(names_from(self.tasks, PAPER_TASKS, "tasks")))
        check_integer("plants", self.plants, 0, MAX_PLANTS)
        check_integer("realisations", self.realisations, 1, MAX_REALISATIONS)
        if self.split not in SPLITS:
            raise ValueError(f"split must be one of {list(SPLITS)}; got {self.split!r}")
        object.__setattr__(self, "profiles", tuple(profile_names(self.profiles, "plant")))
        object.__setattr__(self, "dt", check_dt(self.dt))

    def episodes(self, profiles: Sequence[str] | None = None) -> list[tuple[str, int, int]]:
        """Each task's episodes on ``profiles`` (default: all of the grid's), as
        :attr:`Cell.episode`: per profile, the calibrated instance's realisations, then the randomised plants."""
        return [
            (profile, i, r)
            for profile in (self.profiles if profiles is None else profiles)
            for i, r in [*((0, r) for r in range(self.realisations)), *((i, 0) for i in range(1, self.plants + 1))]
        ]

    def cells(self) -> list[Cell]:
        """All cells, agent by agent, task by task, episode by episode (:meth:`episodes`)."""
        return [
            Cell(agent, task, profile, i, self.dt, r, self.split)
            for agent in self.agents
            for task in self.tasks
            for profile, i, r in self.episodes()
        ]

    def episodes_sha256(self) -> str:
        """sha256 of the grid's episodes as an agent plays them (task, profile, plant, realisation,
        seed, whether randomised, control period): the definition of its test (or selection) set."""
        cells = [Cell("", task, p, i, self.dt, r, self.split) for task in self.tasks for p, i, r in self.episodes()]
        text = "\n".join(
            f"{c.task}/{c.profile}/{c.plant_index}/{c.realisation}/{c.seed}/{c.randomize}/{c.dt!r}" for c in cells
        )
        return hashlib.sha256(text.encode()).hexdigest()


def installed_versions(names: Iterable[str]) -> dict[str, str]:
    """Python's version and, by the names given, those of the packages of ``names`` that are
    installed, from their metadata (nothing is imported)."""
    versions = {"python": sys.version.split()[0]}
    for name in names:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            pass
    return versions


@lru_cache(maxsize=1)
def library_versions() -> dict[str, str]:
    """Python's and the installed :data:`VERSIONED_PACKAGES`' versions in this process."""
    return installed_versions(VERSIONED_PACKAGES)


class CellFailed(RuntimeError):
    """An agent or the episode raised inside a cell; the message names the cell."""


def source_packages() -> list[str]:
    """Packages whose files (code, configs, trained models) define what a cell computes: ``dea_gym``
    and those of the built-in agents (:func:`dea_gym.agents.registry.builtin_packages`)."""
    return ["dea_gym", *builtin_packages()]


def source_fingerprint() -> str:
    """sha256 over the paths and contents of every file of :func:`source_packages` (``__pycache__``
    left out): cells computed from other code, configs or models are recomputed, not reused."""
    digest = hashlib.sha256()
    for package in source_packages():
        root = Path(import_module(package).__file__).resolve().parent
        for path in sorted(p for p in root.rglob("*") if p.is_file() and "__pycache__" not in p.parts):
            digest.update(f"{package}/{path.relative_to(root).as_posix()}\0".encode())
            digest.update(hashlib.sha256(path.read_bytes()).digest())
    return digest.hexdigest()


def agent_sources(agents: Iterable[str], source: str) -> dict[str, str]:
    """The source fingerprint of each agent's cells: ``source`` (:func:`source_fingerprint`) for a
    built-in agent; for an agent from outside ``baselines``, a sha256 over ``source``, its spec
    and its module's files (:func:`dea_gym.agents.registry.module_fingerprint`), so that its cells
    are recomputed when it changes."""
    sources = {}
    for agent in agents:
        module = agent_module(agent)
        sources[agent] = (
            source
            if module is None
            else hashlib.sha256(f"{source}\0{agent}\0{module_fingerprint(module)}".encode()).hexdigest()
        )
    return sources


def agent_search_path(agents: Iterable[str]) -> tuple[str, ...]:
    """The ``sys.path`` entries that the modules of agents from outside ``baselines`` were imported
    from (for an agent in ``mymod.py`` in the current directory: that directory); workers put them
    on their own ``sys.path`` (:func:`run_group`)."""
    roots = (module_root(module) for module in map(agent_module, agents) if module is not None)
    return tuple(dict.fromkeys(root for root in roots if root is not None))


def check_agents(agents: Iterable[str]) -> None:
    """Make each agent from outside ``baselines`` once, so a factory that raises or does not
    return an :class:`~dea_gym.agents.Agent` stops a run before any cell (an
    :class:`~dea_gym.agents.AgentSpecError`)."""
    for agent in agents:
        if agent_module(agent) is not None:
            make_agent(agent)


Group = tuple[Cell, ...]
"""Cells played together (:func:`cell_groups`)."""


def cell_groups(cells: Iterable[Cell]) -> list[Group]:
    """``cells`` in the groups that play together, in lockstep (:func:`run_group`): those of one
    agent, profile, control period and seed set, each on its task and plant (calibrated or
    randomised), in the order of ``cells``."""
    groups: dict[tuple[Any, ...], list[Cell]] = {}
    for cell in cells:
        groups.setdefault((cell.agent, cell.profile, cell.dt, cell.split), []).append(cell)
    return [tuple(group) for group in groups.values()]


def run_group(group: Group, search_path: Sequence[str] = ()) -> list[dict[str, Any]]:
    """Run the cells of ``group`` (one of :func:`cell_groups`) together with
    :func:`dea_gym.evaluation.run_episodes` (each the numbers of its own
    :func:`dea_gym.evaluation.run_episode`, which runs a group of one) and return each one's result:
    the cell, the metrics (µm, kV, as ``run_episode`` gives them), the agent's ``trials`` and
    ``knowledge`` (:class:`dea_gym.agents.Knowledge`), the library versions, its share of the group's
    wall-clock seconds, its agent's time per period and, for the calibrated plant's first
    realisation, the trace ``t, x_ref, x, voltage`` (SI) for the plots.

    ``search_path`` (:func:`agent_search_path`) is put in front of ``sys.path`` first (each entry not yet
    on it), so a worker imports an agent's module from where the caller found it."""
    from dea_gym.evaluation import run_episode, run_episodes

    for entry in reversed(search_path):
        if entry not in sys.path:
            sys.path.insert(0, entry)
    first = group[0]
    start = time.perf_counter()
    try:
        agent, batch = agent_batch(partial(make_agent, first.agent), len(group))
        _single_thread_torch()
        seeds = [cell.seed for cell in group]
        where = {"plant": first.profile, "dt": first.dt}
        if len(group) == 1:  # one episode: the scalar env, whose step costs less than the vector env's for one
            episodes = [run_episode(agent, first.task, seed=seeds[0], randomize=first.randomize, **where)]
        else:
            tasks, randomizes = [cell.task for cell in group], [cell.randomize for cell in group]
            episodes = run_episodes(batch, tasks, seeds=seeds, randomize=randomizes, **where)
    except Exception as e:
        keys = ", ".join(cell.key for cell in group)
        raise CellFailed(f"cells {keys} ({first.describe()}, ...) failed: {type(e).__name__}: {e}") from e
    seconds = (time.perf_counter() - start) / len(group)
    return [_result(cell, episode, agent, seconds) for cell, episode in zip(group, episodes, strict=True)]


def _result(cell: Cell, episode: Episode, agent: Agent, seconds: float) -> dict[str, Any]:
    """What the store keeps of ``cell``'s ``episode`` (:func:`run_group`)."""
    metrics = {k: v.item() if isinstance(v, np.generic) else v for k, v in episode.metrics.items()}
    trace = None
    if cell.plant_index == 0 and cell.realisation == 0:
        trace = {name: np.asarray(getattr(episode, name), dtype=np.float32) for name in ("t", "x_ref", "x", "voltage")}
    return {
        "cell": cell.describe(),
        "metrics": metrics,
        "trials": agent.trials,
        "knowledge": agent.knowledge.as_dict(),
        "versions": library_versions(),
        "seconds": seconds,
        "act_ms": {"mean": episode.act_ms_mean, "max": episode.act_ms_max},
        "trace": trace,
    }


def _single_thread_torch() -> None:
    """One torch thread per cell: the same kernels (so the same numbers) under every executor, and
    no oversubscription of the cores the executor already fills."""
    torch = sys.modules.get("torch")
    if torch is not None and torch.get_num_threads() != 1:
        torch.set_num_threads(1)
