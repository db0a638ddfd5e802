"""Steps per second of DEAActuator-v0 (scalar and batched) next to Pendulum-v1 (``dea_gym.speed``),
against the project's speed targets; where one is missed, where the time of a step goes.

python scripts/bench_speed.py [--duration 3] [--sizes 256 4096 16384] [--no-memory] [--no-profile] [--json]
"""

from __future__ import annotations

import json
import sys
from collections.abc import Sequence
from typing import Any

from dea_gym import speed

TARGET_SCALAR = 1.0
"""The scalar twin step at least as fast as Pendulum-v1's (ratio)."""
TARGET_VECTOR_RATE = 5e6
"""The vector env at N = 4096, env-steps per second."""
TARGET_VECTOR_RATIO = 50.0
"""The vector env at N = 4096 against SyncVectorEnv(Pendulum-v1) at N = 256 (ratio)."""


def targets_met(result: dict[str, Any]) -> dict[str, bool]:
    """Each target that ``result`` (:func:`dea_gym.speed.measure`) has the figures for: met or not."""
    figures = result["figures"]
    twin = next(f for f in figures if f["name"] == "DEAActuator-v0 twin")
    at_4096 = next((f for f in figures if f["num_envs"] == 4096 and "vector" in f["name"]), None)
    targets = {f"scalar twin / Pendulum-v1 >= {TARGET_SCALAR:g}": twin["ratio"] >= TARGET_SCALAR}
    if at_4096 is not None:
        targets[f"vector N=4096 >= {TARGET_VECTOR_RATE:g} env-steps/s"] = at_4096["steps_per_s"] >= TARGET_VECTOR_RATE
        targets[f"vector N=4096 / SyncVectorEnv(Pendulum) N=256 >= {TARGET_VECTOR_RATIO:g}"] = (
            at_4096["ratio"] >= TARGET_VECTOR_RATIO
        )
    return targets


def main(argv: Sequence[str] | None = None) -> int:
    parser = speed.build_parser()
    parser.add_argument("--no-profile", action="store_true", help="skip the profiles (run when a target is missed)")
    args = parser.parse_args(argv)
    result = speed.measured(args)
    result["targets_met"] = targets_met(result)
    if not args.no_profile and not all(result["targets_met"].values()):
        result["profiles"] = {
            "the scalar twin step": speed.profile("scalar", 3000),
            "the vector env step at N=4096": speed.profile("vector", 20),
        }
    print(json.dumps(result, indent=2) if args.json else speed.format_table(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
