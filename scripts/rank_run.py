"""A training run's model on the selection grid: mean e_rms, and its ratio to the feedforward's.

Runs the run's ``best.zip`` (or ``final.zip``) on every cell of the selection grid (the six paper
tasks on each twin's calibrated instance and 3 randomised draws, with validation seeds:
:func:`dea_gym.seeds.selection_seed`, never a test seed), with the same episode function as the
benchmark (:func:`dea_gym.evaluation.run_episode`), and the feedforward on the same cells. Prints
the means over all cells and per twin (µm).

This is where features, training plants and settings are compared: 72 episodes a candidate, each
paired with the feedforward on the same episode. One run is one training seed, and seeds of the
same settings differ (residual-td3's five ranged from 0.56 to 1.09 of the feedforward on the
former leaderboard): compare candidates over several seeds, never on the test set.

    python scripts/rank_run.py runs/DEAActuator-v0__residual-ppo__0__1797481043
    python scripts/rank_run.py RUN --model final --algo ppo
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import torch

from baselines import make_agent
from baselines.rl.agent import SB3Agent, model_companions, read_manifest
from dea_gym.benchmark.grid import BenchmarkSpec, default_profiles
from dea_gym.evaluation import run_episode

SELECTION_PLANTS = 3
"""Randomised plants of the selection grid per twin and task (besides the calibrated instance)."""


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", type=Path, help="a run directory of dea-gym train (with manifest.json)")
    parser.add_argument("--model", choices=("best", "final"), default="best")
    parser.add_argument("--algo", choices=("ppo", "sac", "td3"), default=None, help="default: the manifest's")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)  # as the benchmark's cells
    (entry,) = read_manifest(args.run).values()
    model = args.run / f"{args.model}.zip"
    residual = entry.get("residual_scale") is not None
    scale, zero, vecnormalize = model_companions(model, residual, None, None)
    spec = BenchmarkSpec(
        agents=("feedforward",), tasks="all", profiles=default_profiles(), plants=SELECTION_PLANTS, split="validation"
    )
    algo = args.algo or entry["algorithm"]

    def e_rms(agent, cell) -> float:
        episode = run_episode(
            agent, cell.task, plant=cell.profile, dt=cell.dt, seed=cell.seed, randomize=cell.randomize
        )
        return episode.metrics["e_rms"]

    rows = []
    for cell in spec.cells():
        policy = SB3Agent.from_file(model, algo, scale, vecnormalize, zero)
        rows.append((cell.profile, e_rms(policy, cell), e_rms(make_agent("feedforward"), cell)))
    print(f"{args.run.name} {args.model}.zip on the {len(rows)} cells of the selection grid (e_rms, um):")
    for profile in ("all", *spec.profiles):
        chosen = np.array([r[1:] for r in rows if profile in ("all", r[0])])
        rl, ff = chosen.mean(axis=0)
        print(f"  {profile:12s} {rl:7.3f}  feedforward {ff:7.3f}  ratio {rl / ff:.3f}")


if __name__ == "__main__":
    main()
