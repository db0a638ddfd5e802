"""How much an agent's e_rms on one task of the calibrated twin moves with the sensor's noise alone.

Runs each agent on ``--task`` (default ``triangle-1``) of the calibrated (not randomised) twin,
once per noise seed: the plant is the same in every episode, only the sensor's noise (and so a
residual policy's sensor zero) is drawn anew. The seeds are validation seeds
(:func:`dea_gym.seeds.selection_seed` of plant 0, realisations 0, 1, ...), never test seeds. Prints
each agent's e_rms per seed, its min, max, mean and standard deviation (µm).

On 9 seeds, the residual-ppo@seed0 shipped before the tare (``first-reading``) scored
0.664-3.633 um (std 0.948) and the same training run with ``sensor_zero: tare`` 0.705-0.806 um
(std 0.033); the residual-ppo@seed0 shipped now, retrained from its study with the tare,
0.614-0.694 um (std 0.028); the feedforward, open loop, 1.410 um on every seed.

    python scripts/noise_spread.py residual-ppo@seed0 feedforward
    python scripts/noise_spread.py --run runs/tuning/residual-ppo/DEAActuator-v0__residual-ppo__0__1797481043
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import torch

from baselines import make_agent
from baselines.rl.agent import SB3Agent, model_companions, read_manifest
from dea_gym.evaluation import run_episode
from dea_gym.seeds import MAX_REALISATIONS, selection_seed


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("agents", nargs="*", help="agent names (dea-gym list-agents)")
    parser.add_argument(
        "--run", type=Path, action="append", default=[], help="a dea-gym train run directory (its best.zip)"
    )
    parser.add_argument("--task", default="triangle-1")
    parser.add_argument("--plant", default="twin")
    parser.add_argument("--seeds", type=int, default=MAX_REALISATIONS, help=f"noise seeds, 2 to {MAX_REALISATIONS}")
    args = parser.parse_args(argv)
    if not 2 <= args.seeds <= MAX_REALISATIONS:
        parser.error(
            f"--seeds must be in [2, {MAX_REALISATIONS}] (the selection grid's noise realisations); got {args.seeds}"
        )
    if not args.agents and not args.run:
        parser.error("give agent names or --run")
    torch.set_num_threads(1)  # as the benchmark's cells
    makers = {name: (lambda name=name: make_agent(name)) for name in args.agents}
    for run in args.run:
        (entry,) = read_manifest(run).values()
        scale, zero, vecnormalize = model_companions(
            run / "best.zip", entry.get("residual_scale") is not None, None, None
        )
        makers[str(run)] = lambda run=run, entry=entry, scale=scale, zero=zero, vn=vecnormalize: SB3Agent.from_file(
            run / "best.zip", entry["algorithm"], scale, vn, zero
        )
    seeds = [selection_seed(0, r) for r in range(args.seeds)]
    print(f"e_rms (um) on {args.task}, {args.plant} calibrated, noise seeds {seeds[0]}..{seeds[-1]}:")
    for name, make in makers.items():
        scores = np.array(
            [run_episode(make(), args.task, plant=args.plant, seed=s, randomize=False).metrics["e_rms"] for s in seeds]
        )
        print(
            f"{name}: min {scores.min():.3f}  max {scores.max():.3f}  mean {scores.mean():.3f}  "
            f"std {scores.std(ddof=1):.3f}  [{' '.join(f'{v:.3f}' for v in scores)}]"
        )


if __name__ == "__main__":
    main()
