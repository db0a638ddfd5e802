"""The physical floor of the 5 Hz sine: the least e_rms any voltage sequence in [0, 10 kV] can reach,
by one dense optimisation over the whole task, with where its error lies (the oracle floor of every
task, :mod:`dea_gym.benchmark.oracle`, optimises by receding windows and reaches the same values here).

    PYTHONPATH=. python scripts/sine_floor.py [--plants 4] [--profile twin] [--iterations 12]

A DIAGNOSTIC, not an agent: it reads the evaluation plants' hidden configuration (the benchmark's
plants, :func:`dea_gym.seeds.test_seed`: the calibrated instance and the randomised
ones). For each plant it minimises the squared error of the TRUE displacement against the
reference of ``sine-5hz`` over the voltage sequence itself (one voltage per control period, bounded to the
amplifier's ``[0, v_max]``):

- the variable is the squared voltage per period, in kV^2 (the force is nearly linear in it, and
  0 V is a bound, not a kink);
- Gauss-Newton: the Jacobian of the displacement record with respect to every period's squared
  voltage is a forward difference, all columns simulated in one batch of the true plant
  (``dea_gym.plant.run_open_loop``), with the DAC off (its 0.3 V steps would drown the difference);
  each step is a bounded linear least squares (:func:`baselines.ilc.bounded_least_squares`),
  halved until the true cost falls;
- it starts from Eq. (2) of the true membrane with its Maxwell branches
  (:func:`dea_gym.physics.feedforward.visco_voltages`, amplifier lag not inverted).

The optimum is then replayed through ``dea_gym.evaluation.run_episode`` on the plant as the
benchmark runs it (DAC, sensor noise, latency: open loop, so noise and latency cannot change the
true displacement; the DAC can, slightly). The plant is deterministic and its sensor only reads
it, so whatever a controller does, closed loop or not, its true displacement is that of some
voltage sequence: the optimum bounds every agent (up to the optimiser's convergence).

Printed per plant: e_rms of the optimum (optimiser's plant and benchmark replay), e_rms in the
first period (which starts at rest with every branch relaxed) and in the rest, the first period's
share of the squared error, the share of the samples where the reference is below ``LOW`` (the
sine's bottoms) in it, and the periods held at 0 V. The Jacobian is an ``n x n`` batch, about 6 s
per iteration for the 2000 periods of the task at 1 ms.
"""

from __future__ import annotations

import argparse
from dataclasses import replace

import numpy as np

from baselines.ilc import bounded_least_squares
from dea_gym.benchmark.oracle import Replay
from dea_gym.envs.dea_actuator import DEAActuatorEnv
from dea_gym.evaluation import run_episode
from dea_gym.physics.feedforward import visco_voltages
from dea_gym.plant import PlantConfig, run_open_loop
from dea_gym.seeds import test_seed
from dea_gym.tasks import get_task

UM = 1e-6
KV2 = 1e6
"""The optimisation variable's unit, V^2 (kV^2)."""
STEP_KV2 = 1e-2
"""Forward-difference step of the Jacobian, kV^2 (0.1 kV from 0 V, 1.7 V at 3 kV)."""
TASK = "sine-5hz"
LOW = 10 * UM
"""Reference below which a sample counts as a bottom of the sine, m."""


def evaluation_plants(profile: str, task: str, plants: int) -> list[PlantConfig]:
    """The benchmark's evaluation plants of ``profile``: index 0 the calibrated instance, 1..``plants``
    the randomised draws, made exactly as ``dea_gym.evaluation.run_episode`` makes them."""
    configs = []
    for i in range(plants + 1):
        env = DEAActuatorEnv(task=task, plant=profile, randomize=i > 0)
        env.reset(seed=test_seed(profile, task, i))
        configs.append(env.plant.config)
    return configs


def batched(config: PlantConfig, size: int) -> PlantConfig:
    """``size`` copies of ``config`` as one batch, without the DAC (smooth in the voltage)."""
    membrane = config.membrane.replace(M=np.full(size, config.membrane.M))
    return replace(config, membrane=membrane, dac=None)


def displacement(config: PlantConfig, w: np.ndarray, dt: float) -> np.ndarray:
    """True displacement after each period for squared voltages ``w`` (kV^2), m."""
    return run_open_loop(config, np.sqrt(w * KV2), dt).x


def jacobian(batch: PlantConfig, w: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """``(x(w), dx/dw)`` (um, um per kV^2), by forward differences in one batch (last member: ``w``)."""
    n = len(w)
    perturbed = np.repeat(w[:, None], n + 1, axis=1)
    perturbed[np.arange(n), np.arange(n)] += STEP_KV2
    x = displacement(batch, perturbed, dt) / UM
    return x[:, -1], (x[:, :-1] - x[:, -1:]) / STEP_KV2


def optimise(
    config: PlantConfig, target: np.ndarray, w: np.ndarray, dt: float, iterations: int, w_max: float
) -> np.ndarray:
    """Gauss-Newton on the squared voltages ``w`` (kV^2) within ``[0, w_max]`` (module doc)."""
    batch = batched(config, len(w) + 1)
    smooth = batched(config, 1)

    def cost(w_: np.ndarray) -> float:
        return float(np.sum((displacement(smooth, w_[:, None], dt)[:, 0] / UM - target) ** 2))

    current = cost(w)
    print(f"    start: e_rms {np.sqrt(current / len(w)):.4f} um")
    for it in range(iterations):
        x, jac = jacobian(batch, w, dt)
        step = bounded_least_squares(
            lambda d, jac=jac: jac @ d, lambda r, jac=jac: jac.T @ r, target - x, -w, w_max - w, iterations=5000
        )
        scale = 1.0
        for _ in range(20):
            trial = np.clip(w + step, 0.0, w_max)
            new = cost(trial)
            if new < current:
                break
            step, scale = 0.5 * step, 0.5 * scale
        else:
            break
        gain, current, w = current - new, new, trial
        print(f"    iteration {it + 1}: e_rms {np.sqrt(current / len(w)):.4f} um (step x {scale:g})")
        if gain < 1e-4 * current:
            break
    return w


def rms(a: np.ndarray) -> float:
    return float(np.sqrt(np.mean(a * a)))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--plants", type=int, default=4, help="randomised plants besides the calibrated one")
    parser.add_argument("--profile", default="twin")
    parser.add_argument("--dt", type=float, default=1e-3)
    parser.add_argument("--iterations", type=int, default=12)
    args = parser.parse_args()
    task = get_task(TASK)
    n = task.steps(args.dt)
    t = (np.arange(n) + 1) * args.dt
    target = task.position(t) / UM
    first = t <= 1.0 / task.frequency
    low = target < LOW / UM
    rows = []
    for i, config in enumerate(evaluation_plants(args.profile, TASK, args.plants)):
        print(f"plant {i} (seed {test_seed(args.profile, TASK, i)}):")
        w_max = (config.amplifier.v_max / 1e3) ** 2
        start, _ = visco_voltages(task, args.dt, n, config.membrane)
        w = optimise(config, target, np.minimum((start / 1e3) ** 2, w_max), args.dt, args.iterations, w_max)
        e = displacement(batched(config, 1), w[:, None], args.dt)[:, 0] / UM - target
        volts = np.sqrt(w * KV2)
        replay = run_episode(
            Replay(volts), task, plant=args.profile, dt=args.dt, seed=test_seed(args.profile, TASK, i), randomize=i > 0
        )
        share = float(np.sum(e[first] ** 2) / np.sum(e * e)), float(np.sum(e[low] ** 2) / np.sum(e * e))
        rows.append(
            (i, rms(e), replay.metrics["e_rms"], rms(e[first]), rms(e[~first]), *share, int(np.sum(volts < 1.0)))
        )
    print(
        f"\nfloor of {TASK} on profile {args.profile}, um "
        f"(first: the first period, 0-0.2 s; bottoms: x_ref < {LOW / UM:g} um)"
    )
    print(
        "| plant | e_rms (no DAC) | e_rms (benchmark replay) | first period | rest "
        "| first's share of e^2 | bottoms' share of e^2 | periods at 0 V |"
    )
    print(
        "|-------|----------------|--------------------------|--------------|------|----------------------|-----------------------|----------------|"
    )
    for i, *r in rows:
        print(
            f"| {i} | {r[0]:.3f} | {r[1]:.3f} | {r[2]:.3f} | {r[3]:.3f} "
            f"| {100 * r[4]:.1f} % | {100 * r[5]:.1f} % | {r[6]} |"
        )
    means = np.mean([r[1:] for r in rows], axis=0)
    print(
        f"| mean | {means[0]:.3f} | {means[1]:.3f} | {means[2]:.3f} | {means[3]:.3f} "
        f"| {100 * means[4]:.1f} % | {100 * means[5]:.1f} % | {means[6]:.0f} |"
    )


if __name__ == "__main__":
    main()
