"""Vector-env env-steps per second with the default threads, on a quiet machine and with one core
busy (``--busy``: a spinning Python process started here, killed at the end). Best of 3 rounds at
N = 256 and N = 4096. Run it for another version of the package too, alternately:

    python scripts/bench_threads.py --busy && PYTHONPATH=/tmp/head python scripts/bench_threads.py --busy
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time

import gymnasium as gym
import numpy as np

import dea_gym


def rate(n: int) -> float:
    """Best of 3 rounds of about 200 k env-steps, env-steps/s."""
    envs = gym.make_vec("DEAActuator-v0", num_envs=n, vectorization_mode="vector_entry_point")
    envs.reset(seed=0)
    actions = np.zeros((n, 1), np.float32)
    envs.step(actions)
    steps, best = max(1, 200_000 // n), 0.0
    for _ in range(3):
        start = time.perf_counter()
        for _ in range(steps):
            envs.step(actions)
        best = max(best, steps * n / (time.perf_counter() - start))
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--busy", action="store_true", help="keep one core busy with a spinning process")
    args = parser.parse_args()
    busy = subprocess.Popen([sys.executable, "-c", "while True: pass"]) if args.busy else None
    try:
        rates = {n: rate(n) for n in (256, 4096)}
    finally:
        if busy is not None:
            busy.kill()
    where = "one core busy" if args.busy else "no extra load"
    print(f"{dea_gym.__file__} ({where}): " + ", ".join(f"N={n}: {r / 1e6:.3f} M/s" for n, r in rates.items()))


if __name__ == "__main__":
    main()
