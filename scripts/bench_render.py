"""Milliseconds per ``rgb_array`` frame of DEAActuator-v0: the median and the worst of 500 frames,
one after each step of a sine-5hz episode on the twin (after 1000 steps, so the trace is full).

Run it for another version of the package too, to compare side by side:

    python scripts/bench_render.py && PYTHONPATH=/tmp/head python scripts/bench_render.py
"""

from __future__ import annotations

import time

import gymnasium as gym
import numpy as np

import dea_gym


def main() -> None:
    env = gym.make("DEAActuator-v0", task="sine-5hz", render_mode="rgb_array")
    env.reset(seed=0)
    for _ in range(1000):
        env.step(np.zeros(1, np.float32))
    env.render()
    times = []
    for _ in range(500):
        env.step(np.zeros(1, np.float32))
        start = time.perf_counter()
        frame = env.render()
        times.append(time.perf_counter() - start)
    print(
        f"{dea_gym.__file__}: frame {frame.shape}, median {1e3 * np.median(times):.2f} ms, "
        f"worst {1e3 * max(times):.2f} ms, render_fps {env.metadata['render_fps']}"
    )


if __name__ == "__main__":
    main()
