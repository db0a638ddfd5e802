"""The oracle floor: the lowest true-displacement e_rms a 0-10 kV voltage sequence reaches on each
paper task and evaluation plant, found with full knowledge of the plant.

    PYTHONPATH=. python scripts/oracle_floor.py [--tasks all] [--plants 3] [--out results/oracle]

A DIAGNOSTIC, not an agent: it reads the evaluation plants' hidden configuration (the benchmark's
plants, :func:`dea_gym.benchmark.seeds.evaluation_seed`: each twin's calibrated instance and its
randomised ones, made exactly as ``dea_gym.evaluation.run_episode`` makes them). It generalises
``scripts/sine_floor.py`` (a dense Gauss-Newton over the whole 2 s sine) to the 5-8 s tasks by a
receding horizon:

- the variable is the squared voltage per period, in kV^2, bounded to the amplifier's range;
- from the plant's state at period ``k`` it optimises the next ``--window`` periods: Gauss-Newton,
  the Jacobian by forward differences, every column simulated in one batch of the true plant
  started from that state, each step a bounded linear least squares (``scipy.optimize.lsq_linear``)
  halved until the true cost of the window falls;
- it keeps the first ``--commit`` periods, advances the plant over them, and moves on;
- it starts from Eq. (2) of the true membrane with its Maxwell branches
  (:func:`baselines.visco_feedforward.visco_voltages`, amplifier lag not inverted);
- the DAC is off while optimising (its steps would drown the differences) and the optimum is
  replayed through ``run_episode`` on the plant as the benchmark runs it, whose e_rms is stored.

The plant is deterministic and its sensor only reads it, so whatever an agent does, closed loop or
not, its true displacement is that of some voltage sequence. The stored e_rms is one such
sequence's: an achievable value, an upper bound of the true floor (a receding horizon and a local
optimiser need not find the global optimum), which an agent beats only where this optimiser
stopped short. ``results/oracle/floor.json`` holds one entry per task x plant with the sha256 of
the twin data it was computed on; a run skips the entries it finds for today's data, so an
interrupted run resumes and a changed twin is recomputed (runs on other profiles may share the file:
each rereads it before it adds an entry).
"""

from __future__ import annotations

import argparse
import json
import os
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
from scipy.optimize import lsq_linear
from sine_floor import Replay  # the script's folder is on sys.path when it runs

from baselines.visco_feedforward import visco_voltages
from dea_gym.benchmark.grid import DEFAULT_PLANTS, default_profiles
from dea_gym.benchmark.seeds import evaluation_seed
from dea_gym.envs.dea_actuator import DEAActuatorEnv
from dea_gym.evaluation import run_episode
from dea_gym.plant import Plant, PlantConfig, twin_data_sha256
from dea_gym.tasks import PAPER_TASKS, Trajectory

UM = 1e-6
KV2 = 1e6
"""The optimisation variable's unit, V^2 (kV^2)."""
STEP_KV2 = 1e-2
"""Forward-difference step of the Jacobian, kV^2."""


def evaluation_plant(profile: str, task: str, index: int) -> PlantConfig:
    """Evaluation plant ``index`` of ``profile`` (0: the calibrated instance), made as ``run_episode`` makes it."""
    env = DEAActuatorEnv(task=task, plant=profile, randomize=index > 0)
    env.reset(seed=evaluation_seed(index))
    return env.plant.config


def run_from(config: PlantConfig, start: tuple[tuple, float], w: np.ndarray, dt: float) -> np.ndarray:
    """True displacement (m) after each period of the columns of ``w`` (kV^2, shape ``(periods,
    members)``), every member started from ``start`` (a one-plant state and amplifier output)."""
    plant = Plant(config.batch(w.shape[1]))
    state, voltage = start
    plant.state[:] = np.array(state)[:, None]
    plant.voltage = np.full(w.shape[1], voltage)
    x = np.empty_like(w)
    volts = np.sqrt(w * KV2)
    for k in range(len(w)):
        plant.step(volts[k], dt)
        x[k] = plant.x
    return x


def optimise_window(
    config: PlantConfig, start: tuple[tuple, float], target: np.ndarray, w: np.ndarray, dt: float, iterations: int
) -> np.ndarray:
    """Gauss-Newton on the squared voltages ``w`` of one window from ``start`` (module doc)."""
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


def floor(config: PlantConfig, task: Trajectory, dt: float, window: int, commit: int, iterations: int) -> np.ndarray:
    """The receding-horizon optimum's voltages (V, one per period) for ``task`` on ``config``."""
    smooth = replace(config, dac=None)
    n = task.steps(dt)
    target = task.position((np.arange(n) + 1) * dt) / UM
    w_max = (config.amplifier.v_max / 1e3) ** 2
    start_volts, _ = visco_voltages(task, dt, n, config.membrane)
    w = np.minimum((start_volts / 1e3) ** 2, w_max)
    plant = Plant(smooth)
    for k in range(0, n, commit):
        end = min(n, k + window)
        w[k:end] = optimise_window(smooth, (plant.state, plant.voltage), target[k:end], w[k:end], dt, iterations)
        for j in range(k, min(n, k + commit)):
            plant.step(float(np.sqrt(w[j] * KV2)), dt)
    return np.sqrt(w * KV2)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--tasks", default="all", help=f"'all' or a comma list of {list(PAPER_TASKS)}")
    parser.add_argument("--plants", type=int, default=DEFAULT_PLANTS, help="randomised plants per twin")
    parser.add_argument("--profiles", default=",".join(default_profiles()), help="comma list of plant profiles")
    parser.add_argument("--window", type=int, default=300, help="periods optimised at a time")
    parser.add_argument("--commit", type=int, default=150, help="periods kept of each window")
    parser.add_argument("--iterations", type=int, default=6, help="Gauss-Newton iterations per window")
    parser.add_argument("--dt", type=float, default=1e-3)
    parser.add_argument("--out", type=Path, default=Path("results/oracle"))
    args = parser.parse_args()
    tasks = list(PAPER_TASKS) if args.tasks == "all" else args.tasks.split(",")
    path = args.out / "floor.json"
    args.out.mkdir(parents=True, exist_ok=True)
    stored = json.loads(path.read_text()) if path.is_file() else {}
    command = (
        f"PYTHONPATH=. python scripts/oracle_floor.py --tasks {args.tasks} --plants {args.plants} --profiles "
        f"{args.profiles} --window {args.window} --commit {args.commit} --iterations {args.iterations}"
    )
    for profile in args.profiles.split(","):
        data = twin_data_sha256(profile) if profile.startswith("twin") else "none"
        for task in tasks:
            for index in range(args.plants + 1):
                key = f"{task}/{profile}/{index}"
                if stored.get(key, {}).get("twin_data_sha256") == data:
                    continue
                began = time.perf_counter()
                config = evaluation_plant(profile, task, index)
                volts = floor(config, PAPER_TASKS[task], args.dt, args.window, args.commit, args.iterations)
                metrics = run_episode(
                    Replay(volts), task, plant=profile, dt=args.dt, seed=evaluation_seed(index), randomize=index > 0
                ).metrics
                entry = {
                    "task": task,
                    "profile": profile,
                    "plant": index,
                    "seed": evaluation_seed(index),
                    "e_rms": metrics["e_rms"],
                    "failure": metrics["failure"],
                    "seconds": time.perf_counter() - began,
                    "twin_data_sha256": data,
                    "command": command,
                }
                stored = json.loads(path.read_text()) if path.is_file() else {}  # another run's entries too
                stored[key] = entry
                tmp = path.with_suffix(f".tmp{os.getpid()}")
                tmp.write_text(json.dumps(dict(sorted(stored.items())), indent=1) + "\n")
                tmp.replace(path)  # atomic: an interrupted run keeps every finished entry
                print(f"{key}: e_rms {metrics['e_rms']:.3f} um ({entry['seconds']:.0f} s)", flush=True)


if __name__ == "__main__":
    main()
