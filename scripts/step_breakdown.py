"""Where a step of the vector env goes: milliseconds per step of its parts, at N sub-envs.

Runs the loop of ``gymnasium.utils.performance.benchmark_vector_step`` (sample actions, step) for
``--steps`` steps from a reset, ``--runs`` times, with a timer around each part of the step (the
timers add a little of their own). Parts that run only now and then (refilling the windows, a
wave of resets) are shown per step, averaged over the run.

    python scripts/step_breakdown.py              # N = 4096, 4000 steps, 3 runs
    python scripts/step_breakdown.py --num-envs 16384
"""

from __future__ import annotations

import argparse
import time
from collections import defaultdict
from collections.abc import Callable
from typing import Any

import gymnasium as gym

import dea_gym  # noqa: F401  (registers DEAActuator-v0)
from dea_gym.envs import vector, vector_buffers
from dea_gym.physics import jit
from dea_gym.plant import period


def _timed(owner: Any, name: str, label: str, totals: dict[str, float]) -> None:
    """Replace ``owner.name`` by the same function adding its time to ``totals[label]``."""
    f: Callable = getattr(owner, name)

    def timed(*args, **kwargs):
        start = time.perf_counter()
        try:
            return f(*args, **kwargs)
        finally:
            totals[label] += time.perf_counter() - start

    setattr(owner, name, timed)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--num-envs", type=int, default=4096)
    parser.add_argument(
        "--steps", type=int, default=4000, help="default 4000: one wave of resets ends the 3 s episodes"
    )
    parser.add_argument("--runs", type=int, default=3)
    args = parser.parse_args(argv)
    totals: dict[str, float] = defaultdict(float)
    env = gym.make_vec("DEAActuator-v0", num_envs=args.num_envs, vectorization_mode="vector_entry_point")
    parts = [
        (period if jit.ENABLED else env.unwrapped.plant, "step_batch" if jit.ENABLED else "step", "plant period"),
        (vector, "_step_results" if jit.ENABLED else "_step_result", "readings, rewards, observations"),
        (vector_buffers.ReferenceWindows, "fill", "reference windows (refills, new episodes)"),
        (vector_buffers.NoiseBuffer, "draw", "sensor noise (refills, new episodes)"),
        (vector.DEAActuatorVectorEnv, "_begin_episodes", "episode draws (resets)"),
        (vector.DEAActuatorVectorEnv, "_info", "info"),
        (env.action_space, "sample", "action_space.sample (the benchmark's)"),
    ]
    for owner, name, label in parts:
        _timed(owner, name, label, totals)
    env.reset(seed=0)
    env.step(env.action_space.sample())  # warm up: compiles the kernels
    print(f"vector env, N = {args.num_envs}, {args.steps} steps from a reset, compiled: {jit.ENABLED}")
    for run in range(args.runs):
        env.reset(seed=0)
        totals.clear()
        start = time.perf_counter()
        for _ in range(args.steps):
            env.step(env.action_space.sample())
        total = time.perf_counter() - start
        rest = total - sum(totals.values())

        def per(t: float) -> str:
            return f"{1e3 * t / args.steps:.3f}"

        print(
            f"run {run + 1}: {per(total)} ms per step "
            f"({args.num_envs * args.steps / total / 1e6:.2f} M env-steps/s, sampling included)"
        )
        for _, _, label in parts:
            print(f"  {per(totals[label]):>7} ms  {label}")
        print(f"  {per(rest):>7} ms  the rest (validation, counters, numpy and Python around them)")
    env.close()


if __name__ == "__main__":
    main()
