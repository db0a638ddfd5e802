"""Tuning of the PID gains in ``baselines/configs/pid.yaml`` on the training distribution.

``python -m baselines.tune_pid [--plant twin,twin-offset,twin-creep,nominal] [--episodes 6] [--iterations 120]`` runs a
Nelder-Mead search over ``log(kp, ki, kd, tf)`` (the anti-windup tracking time is set by the rule
``tt = sqrt(Ti Td)``, ``Ti = kp / ki``, ``Td = kd / kp``, floored at the derivative filter's ``tf``,
which is itself kept above ``TF_MIN``)
that minimises the mean true e_rms of the ``pid`` and of the ``feedforward+pid`` agent, keeping
3 dB of gain margin and 30 degrees of phase margin on every plant profile, those of the
out-of-distribution and disturbance tracks included (:mod:`baselines.pid_margins`), over
``--episodes`` references drawn from ``sample_training_task`` on randomised instances of each
profile of ``--plant`` (seeds ``TUNING_SEEDS``, inside the training range below the validation and
evaluation seeds of :mod:`baselines.rl.seeds`). The default profiles are the three twins and the
paper's own Eq. (1) (``nominal``: no latency, lag or viscoelastic damping, so gains tuned on the
twins alone can leave it without margin). It prints the gains as YAML; paste them into
``pid.yaml``. Never the paper tasks, never the evaluation plant seeds.
"""

from __future__ import annotations

import argparse
import math

import numpy as np
from scipy.optimize import minimize

from baselines.feedforward_pid import FeedforwardPID
from baselines.pid import PIDAgent, PIDGains
from baselines.pid_margins import loop_polynomials, margins
from dea_gym.evaluation import run_episode
from dea_gym.plant import PROFILES
from dea_gym.tasks import sample_training_task

TUNING_SEED_START = 8_000
"""First seed of the tuning episodes (reference and plant), inside the training seed range."""
TF_MIN = 0.5e-3
"""Smallest derivative filter time constant searched, s (half a control period: the derivative
stays a filtered one, rolled off below the Nyquist frequency)."""
FAILURE_COST = 1e3
"""e_rms (um) charged for an episode that ends in a failure."""
MIN_GAIN_MARGIN_DB = 3.0
"""Least gain margin (dB) the tuned loop keeps on every plant profile."""
MIN_PHASE_MARGIN_DEG = 30.0
"""Least phase margin (degrees) the tuned loop keeps on every plant profile."""


def gains_from(theta: np.ndarray) -> PIDGains:
    """The gains for the search variables ``log(kp, ki, kd, tf)`` (``tf`` floored at ``TF_MIN``)."""
    kp, ki, kd, tf = (float(v) for v in np.exp(theta))
    tf = max(tf, TF_MIN)
    tt = max(math.sqrt(kd / ki), tf)
    return PIDGains(kp=kp, ki=ki, kd=kd, tf=tf, tt=tt)


def cost(theta: np.ndarray, agent_type: type[PIDAgent], plants: list[str], seeds: list[int]) -> float:
    """Mean true e_rms (um) of the agent with these gains over the tuning episodes of every plant;
    gains whose linearised loop on one of the plant profiles (:data:`dea_gym.plant.PROFILES`) has
    less than ``MIN_GAIN_MARGIN_DB`` of gain margin or ``MIN_PHASE_MARGIN_DEG`` of phase margin
    (:mod:`baselines.pid_margins`) cost ``FAILURE_COST`` plus their shortfall, without an episode."""
    gains = gains_from(theta)
    shortfall = 0.0
    for plant in PROFILES:
        gm, pm, pole = margins(*loop_polynomials(gains, plant))
        shortfall += max(MIN_GAIN_MARGIN_DB - gm, 0.0) + max(MIN_PHASE_MARGIN_DEG - pm, 0.0) / 10.0
        shortfall += 0.0 if pole < 1.0 else 10.0
    if shortfall > 0.0:
        return FAILURE_COST + shortfall
    total = 0.0
    for plant in plants:
        for s in seeds:
            task = sample_training_task(np.random.default_rng(s))
            m = run_episode(agent_type(gains), task, plant=plant, seed=s, randomize=True).metrics
            total += FAILURE_COST if m["failure"] else min(m["e_rms"], FAILURE_COST)
    return total / (len(plants) * len(seeds))


def tune(
    agent_type: type[PIDAgent], start: PIDGains, plants: list[str], episodes: int, iterations: int
) -> tuple[PIDGains, float]:
    """Nelder-Mead from ``start``; returns the best gains and their cost (um)."""
    seeds = list(range(TUNING_SEED_START, TUNING_SEED_START + episodes))
    theta0 = np.log([start.kp, start.ki, start.kd, start.tf])
    result = minimize(
        cost,
        theta0,
        args=(agent_type, plants, seeds),
        method="Nelder-Mead",
        options={"maxfev": iterations, "xatol": 0.02, "fatol": 0.005},
    )
    return gains_from(result.x), float(result.fun)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--plant",
        default="twin,twin-offset,twin-creep,nominal",
        help="plant profiles (a comma list) whose randomised instances tune the gains",
    )
    parser.add_argument("--episodes", type=int, default=6, help="training references (and plants) per cost")
    parser.add_argument("--iterations", type=int, default=120, help="cost evaluations per agent")
    parser.add_argument("--agents", default="pid,feedforward+pid", help="which gain sets to tune")
    args = parser.parse_args(argv)
    starts = {
        "pid": (PIDAgent, PIDGains(kp=0.02, ki=8.0, kd=0.0001, tf=0.002, tt=0.01)),
        "feedforward+pid": (FeedforwardPID, PIDGains(kp=0.006, ki=13.0, kd=0.0002, tf=0.001, tt=0.01)),
    }
    for name in args.agents.split(","):
        agent_type, start = starts[name]
        plants = args.plant.split(",")
        gains, score = tune(agent_type, start, plants, args.episodes, args.iterations)
        print(f"{name}:  # mean e_rms {score:.3f} um on {args.episodes} training episodes of each of {plants}")
        for key in ("kp", "ki", "kd", "tf", "tt"):
            print(f"  {key}: {getattr(gains, key):.6g}")


if __name__ == "__main__":
    main()
