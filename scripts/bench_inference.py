"""Per-step cost of a packaged RL agent's action: the float64 NumPy forward pass against SB3's
``predict(obs, deterministic=True)`` (float32 torch), one observation at a time as an episode
acts, side by side in interleaved rounds (each line its best round), with their largest
difference on the same observations.

    python scripts/bench_inference.py [--rounds 5] [--steps 2000]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import stable_baselines3
import torch

from baselines.rl.agent import SB3Agent, models_dir, read_manifest


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--steps", type=int, default=2000)
    args = parser.parse_args()
    torch.set_num_threads(1)  # as the benchmark's cells run
    print(f"{'model':<18} {'numpy us':>9} {'sb3 us':>8} {'ratio':>7} {'max |diff|':>11}")
    for name, entry in sorted(read_manifest().items()):
        policy = SB3Agent.from_package(name).policy
        model = getattr(stable_baselines3, entry["algorithm"].upper()).load(models_dir() / f"{name}.zip", device="cpu")
        obs = np.random.default_rng(0).uniform(-1, 1, size=(args.steps, policy.observation_size)).astype(np.float32)
        best = {"numpy": np.inf, "sb3": np.inf}

        def sb3(o: np.ndarray, model=model) -> np.ndarray:
            return model.predict(o, deterministic=True)[0]

        for _ in range(args.rounds):
            for kind, act in (("numpy", policy), ("sb3", sb3)):
                start = time.perf_counter()
                for o in obs:
                    act(o)
                best[kind] = min(best[kind], (time.perf_counter() - start) / args.steps)
        diff = max(float(np.max(np.abs(policy(o) - model.predict(o, deterministic=True)[0]))) for o in obs[:200])
        print(
            f"{name:<18} {best['numpy'] * 1e6:>9.1f} {best['sb3'] * 1e6:>8.1f} "
            f"{best['sb3'] / best['numpy']:>6.1f}x {diff:>11.2e}"
        )


if __name__ == "__main__":
    main()
