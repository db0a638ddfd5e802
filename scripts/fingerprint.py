"""Digests of the numbers the simulator produces, to show a refactor left them bit for bit the same.

Three recordings, each reduced to the sha256 of its raw float64 bytes:

- ``scalar-breakdown``: one ``DEAActuator-v0`` episode on the twin, driven by seeded random actions
  until the membrane breaks down (observations, rewards, flags, and the info's x, x_meas, voltage);
- ``vector-autoreset``: a vector env of 8 randomised sub-envs for 3000 steps of seeded random
  actions, through its autoresets (observations, rewards, flags);
- ``evaluate/<agent>/<task>``: the metrics of ``dea-gym evaluate`` for every classical agent on
  every paper task (twin, seed 0).

Run it before and after a change, with and without the compiled step, and compare the files:

    python scripts/fingerprint.py --out before.json && DEA_GYM_JIT=0 python scripts/fingerprint.py --out before-py.json
    ... change ...
    python scripts/fingerprint.py --out after.json --compare before.json
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np

import dea_gym  # noqa: F401  (registers DEAActuator-v0)
from baselines import AGENTS
from baselines.rl.agent import rl_agent_factories
from dea_gym.envs.dea_actuator import failure_name
from dea_gym.evaluation import run_episode
from dea_gym.tasks import PAPER_TASKS


def _digest(*arrays: np.ndarray) -> str:
    h = hashlib.sha256()
    for a in arrays:
        h.update(np.ascontiguousarray(a, dtype=np.float64).tobytes())
    return h.hexdigest()


def scalar_breakdown() -> tuple[str, int, str | None]:
    """The digest, length and failure of a random-action twin episode (it ends in a breakdown)."""
    env = gym.make("DEAActuator-v0", plant="twin")
    obs, _ = env.reset(seed=3)
    rng = np.random.default_rng(3)
    rows, failure = [obs], None
    for _ in range(20000):
        obs, reward, terminated, truncated, info = env.step(rng.uniform(-1.0, 1.0, size=1).astype(np.float32))
        rows.append(np.concatenate([obs, [reward, terminated, truncated, info["x"], info["x_meas"], info["voltage"]]]))
        if terminated or truncated:
            failure = failure_name(info["failure"])
            break
    return _digest(*rows), len(rows), failure


def vector_autoreset() -> tuple[str, int]:
    """The digest and number of episode ends of 3000 random steps of 8 randomised sub-envs."""
    envs = gym.make_vec(
        "DEAActuator-v0", num_envs=8, vectorization_mode="vector_entry_point", plant="twin", randomize=True
    )
    obs, _ = envs.reset(seed=11)
    rng = np.random.default_rng(11)
    rows, ends = [obs], 0
    for _ in range(3000):
        obs, reward, terminated, truncated, _ = envs.step(rng.uniform(-1.0, 1.0, size=(8, 1)).astype(np.float32))
        ends += int(np.sum(terminated | truncated))
        rows += [obs, reward, terminated, truncated]
    return _digest(*rows), ends


def evaluations() -> dict[str, str]:
    """``evaluate/<agent>/<task>`` -> the sha256 of its metrics, as JSON, for every classical agent."""
    rl = set(rl_agent_factories())
    out = {}
    for name in sorted(n for n in AGENTS if n not in rl):
        for task in PAPER_TASKS:
            metrics = run_episode(AGENTS[name](), task, plant="twin", seed=0).metrics
            out[f"evaluate/{name}/{task}"] = hashlib.sha256(json.dumps(metrics, sort_keys=True).encode()).hexdigest()
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, required=True, help="JSON file of the digests")
    parser.add_argument("--compare", type=Path, help="a previous --out file; exit 1 if any digest differs")
    args = parser.parse_args()
    digest, steps, failure = scalar_breakdown()
    record: dict[str, object] = {"scalar-breakdown": {"sha256": digest, "steps": steps, "failure": failure}}
    digest, ends = vector_autoreset()
    record["vector-autoreset"] = {"sha256": digest, "episode_ends": ends}
    record.update(evaluations())
    args.out.write_text(json.dumps(record, indent=1) + "\n")
    print(
        f"wrote {args.out}: breakdown after {steps} steps ({failure}), {ends} vector episode ends, "
        f"{len(record) - 2} evaluations"
    )
    if args.compare:
        before = json.loads(args.compare.read_text())
        changed = sorted(k for k in before.keys() | record.keys() if before.get(k) != record.get(k))
        print("identical to " + str(args.compare) if not changed else "DIFFERENT: " + ", ".join(changed))
        return 1 if changed else 0
    return 0


if __name__ == "__main__":
    sys.exit(main())
