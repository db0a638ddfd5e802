"""Steps per second of dea-gym next to Gymnasium's Pendulum-v1, measured side by side in one run.

Scalar envs go through ``gym.make`` and ``gymnasium.utils.performance.benchmark_step``; vector envs
through ``gym.make_vec`` and ``benchmark_vector_step`` (env-steps per second, autoreset steps not
counted). Each kind runs in interleaved rounds of ``duration`` s, and each line is its best round,
so a burst of load elsewhere (a shared virtual machine) hits every env alike and does not decide a
ratio. A round of a vector env starts from a reset, so one of 3 s at more than 1000 steps per
second holds the wave of resets that ends the 3 s training episodes. Peak memory of each vector env
is measured apart (``tracemalloc`` slows everything down): construction, reset and two reference
chunks of steps. :func:`profile` says where a step's time goes (cProfile: share of own time).
The project's own speed targets are checked by ``scripts/bench_speed.py``, not here.
"""

from __future__ import annotations

import argparse
import cProfile
import json
import platform
import pstats
import resource
import time
import tracemalloc
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.utils.performance import benchmark_step, benchmark_vector_step

import dea_gym  # noqa: F401  (registers DEAActuator-v0)
from dea_gym.physics import jit

VECTOR_SIZES = (256, 4096, 16384)
ROUNDS = 3
"""The envs are measured in this many interleaved rounds; each line is its best round."""


@dataclass
class Figure:
    """One measured line of the table."""

    name: str
    how: str
    num_envs: int
    steps_per_s: float
    ratio: float | None = None
    """To Pendulum-v1 (scalar lines) or to SyncVectorEnv(Pendulum-v1) at N = 256 (vector lines)."""
    peak_memory_mb: float | None = None
    memory_per_env_kb: float | None = None


def _vector_memory(make: Callable[[], Any], steps: int) -> float:
    """Peak traced memory (bytes) of building a vector env, resetting it and stepping it."""
    tracemalloc.start()
    try:
        env = make()
        env.reset(seed=0)
        actions = np.zeros(env.action_space.shape, dtype=np.float32)
        for _ in range(steps):
            env.step(actions)
        _, peak = tracemalloc.get_traced_memory()
        env.close()
    finally:
        tracemalloc.stop()
    return float(peak)


def measure(duration: float = 3.0, sizes: Sequence[int] = VECTOR_SIZES, memory: bool = True) -> dict[str, Any]:
    """Run every benchmark in ``ROUNDS`` rounds of ``duration`` s and return the figures (``to_json``
    layout)."""
    d = duration
    figures: list[Figure] = []

    scalar = {
        "Pendulum-v1": gym.make("Pendulum-v1"),
        "DEAActuator-v0 nominal": gym.make("DEAActuator-v0", plant="nominal", randomize=False),
        "DEAActuator-v0 twin": gym.make("DEAActuator-v0", plant="twin", randomize=True),
    }
    for env in scalar.values():  # warm up: the first step compiles the physics (with numba)
        env.reset(seed=0)
        env.step(env.action_space.sample())
    best = dict.fromkeys(scalar, 0.0)
    for _ in range(ROUNDS):  # interleaved, so a burst of load elsewhere hits every env alike
        for name, env in scalar.items():
            best[name] = max(best[name], benchmark_step(env, target_duration=d, seed=0))
    how = f"gym.make + benchmark_step, best of {ROUNDS}"
    figures += [Figure(name, how, 1, rate, rate / best["Pendulum-v1"]) for name, rate in best.items()]

    def make(n: int) -> gym.vector.VectorEnv:
        return gym.make_vec(
            "DEAActuator-v0", num_envs=n, vectorization_mode="vector_entry_point", plant="twin", randomize=True
        )

    vector = {
        "sync": gym.make_vec("Pendulum-v1", num_envs=256, vectorization_mode="sync"),
        **{n: make(n) for n in sizes},
    }
    for env in vector.values():  # warm up (compiles the batched physics once)
        env.reset(seed=0)
        env.step(env.action_space.sample())
    rates = dict.fromkeys(vector, 0.0)
    for _ in range(ROUNDS):
        for key, env in vector.items():
            rates[key] = max(rates[key], benchmark_vector_step(env, target_duration=d, seed=0))
    steps = 2 * vector[sizes[0]].unwrapped.chunk if sizes else 0
    for env in vector.values():
        env.close()
    sync_rate = rates["sync"]
    figures.append(
        Figure(
            "SyncVectorEnv(Pendulum-v1)",
            f"gym.make_vec sync + benchmark_vector_step, best of {ROUNDS}",
            256,
            sync_rate,
            1.0,
        )
    )
    for n in sizes:
        how = f"gym.make_vec vector_entry_point + benchmark_vector_step, best of {ROUNDS}"
        fig = Figure("DEAActuator-v0 twin vector", how, n, rates[n], rates[n] / sync_rate)
        if memory:
            peak = _vector_memory(lambda n=n: make(n), steps)
            fig.peak_memory_mb, fig.memory_per_env_kb = peak / 2**20, peak / n / 2**10
        figures.append(fig)

    return {
        "date": time.strftime("%Y-%m-%d %H:%M:%S UTC", time.gmtime()),
        "machine": {
            "processor": platform.processor() or platform.machine(),
            "python": platform.python_version(),
            "numpy": np.__version__,
            "gymnasium": gym.__version__,
            "compiled_physics": jit.ENABLED,
        },
        "duration_s": d,
        "figures": [asdict(f) for f in figures],
        "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
    }


def profile(what: str, steps: int, top: int = 8) -> list[dict[str, Any]]:
    """Where the time of ``steps`` steps goes: the ``top`` functions by own time (cProfile), for the
    scalar twin (``what="scalar"``) or the vector env at N = 4096 (``"vector"``)."""
    if what == "scalar":
        env = gym.make("DEAActuator-v0", plant="twin", randomize=True)
    else:
        env = gym.make_vec(
            "DEAActuator-v0", num_envs=4096, vectorization_mode="vector_entry_point", plant="twin", randomize=True
        )
    env.reset(seed=0)
    env.action_space.seed(0)
    actions = [env.action_space.sample() for _ in range(steps)]
    env.step(actions[0])  # warm up: the first step compiles the physics (with numba)
    profiler = cProfile.Profile()
    profiler.enable()
    for a in actions:
        _, _, terminated, truncated, _ = env.step(a)
        if what == "scalar" and (terminated or truncated):
            env.reset()
    profiler.disable()
    env.close()
    stats = pstats.Stats(profiler).stats  # {(file, line, name): (calls, ncalls, tottime, cumtime, callers)}
    total = sum(v[2] for v in stats.values())
    rows = sorted(stats.items(), key=lambda kv: -kv[1][2])[:top]
    return [
        {
            "function": f"{Path(f).name}:{line}({name})",
            "calls_per_step": v[1] / steps,
            "own_share": v[2] / total,
            "cumulative_share": v[3] / total,
        }
        for (f, line, name), v in rows
    ]


def format_profile(name: str, rows: list[dict[str, Any]]) -> str:
    lines = [f"profile of {name} (cProfile, own time):", f"  {'own':>6} {'cum':>6} {'calls/step':>10}  function"]
    for r in rows:
        lines.append(
            f"  {r['own_share']:>6.1%} {r['cumulative_share']:>6.1%} {r['calls_per_step']:>10.1f}  {r['function']}"
        )
    return "\n".join(lines)


def format_table(result: dict[str, Any]) -> str:
    """The figures as a plain-text table (with the targets and profiles of ``result``, if it has them)."""
    lines = [
        f"{'env':<30} {'N':>6} {'steps/s':>12} {'ratio':>8} {'peak MB':>8} {'KB/env':>7}  how",
    ]
    for f in result["figures"]:
        ratio = "" if f["ratio"] is None else f"{f['ratio']:.3g}x"
        peak = "" if f["peak_memory_mb"] is None else f"{f['peak_memory_mb']:.1f}"
        per = "" if f["memory_per_env_kb"] is None else f"{f['memory_per_env_kb']:.2f}"
        lines.append(
            f"{f['name']:<30} {f['num_envs']:>6} {f['steps_per_s']:>12,.0f} {ratio:>8} {peak:>8} {per:>7}  {f['how']}"
        )
    lines.append("ratios: scalar lines to Pendulum-v1, vector lines to SyncVectorEnv(Pendulum-v1) at N=256")
    for name, met in result.get("targets_met", {}).items():
        lines.append(f"target {name}: {'met' if met else 'NOT met'}")
    lines.append(
        "physics: "
        f"{'compiled (numba)' if result['machine'].get('compiled_physics') else 'Python/numpy (numba not installed)'}"
    )
    lines.append(
        f"process peak RSS {result['peak_rss_mb']:.0f} MB; "
        f"best of {ROUNDS} rounds of {result['duration_s']:g} s per line; {result['date']}"
    )
    for name, rows in result.get("profiles", {}).items():
        lines.append(format_profile(name, rows))
    return "\n".join(lines)


def build_parser(parser: argparse.ArgumentParser | None = None) -> argparse.ArgumentParser:
    """Arguments of ``dea-gym bench-speed`` (and ``scripts/bench_speed.py``)."""
    parser = parser or argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--duration", type=float, default=3.0, help=f"seconds per round of a line, {ROUNDS} rounds (default 3)"
    )
    parser.add_argument(
        "--sizes", type=int, nargs="+", default=list(VECTOR_SIZES), help="vector env sizes (default 256 4096 16384)"
    )
    parser.add_argument("--no-memory", action="store_true", help="skip the peak-memory runs")
    parser.add_argument("--json", action="store_true", help="print the figures as JSON")
    return parser


def measured(args: argparse.Namespace) -> dict[str, Any]:
    """:func:`measure` with the options of :func:`build_parser`, checked."""
    if not 0.0 < args.duration <= 600.0:
        raise ValueError(f"--duration must be in (0, 600] s; got {args.duration}")
    if any(not 1 <= n <= 1_000_000 for n in args.sizes):
        raise ValueError(f"--sizes must lie in [1, 1000000]; got {args.sizes}")
    return measure(args.duration, args.sizes, memory=not args.no_memory)


def run(args: argparse.Namespace) -> int:
    """``dea-gym bench-speed``: measure and print."""
    result = measured(args)
    print(json.dumps(result, indent=2) if args.json else format_table(result))
    return 0
