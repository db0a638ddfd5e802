"""Long-run numerical safety of DEAActuator-v0: random actions, some of them meant to break plants,
for a million steps, checking every step.

    nice python scripts/soak.py                 # the full soak (about 10 minutes on 2 cores)
    python scripts/soak.py --scalar-steps 3000 --plants 3 --vector-envs 16 --vector-steps 300   # a short one
    python scripts/soak.py --json

Two parts:

1. The scalar env (``gymnasium.make``) on ``--plants`` randomised twins (``--scalar-steps`` in all,
   shared equally), each plant fixed for its share, training references (a new one every episode).
   The plants are drawn around the calibrated twin with ranges wider than the env's defaults
   (``STRESS_RANGES``); a share gets a lower breakdown field (``LOW_BREAKDOWN_FIELD``) and a share is
   a soft membrane that cannot break down, so it stretches until Part B goes slack.
2. The vector env (``gymnasium.make_vec``, ``--vector-envs`` sub-envs, the default randomised twin)
   for ``--vector-steps`` steps.

Actions come in segments (about 50 steps each, per env): uniform noise, a held level (40 % each),
bang-bang between -1 and 1 every 2-16 steps (6 %; near the 63 Hz resonance this breaks the twin
down), values up to +-3 (10 %; clipped by the env) and full voltage (4 %; the overshoot breaks down
most plants). Every step is checked: the observation (finite, in
the observation space), the reward, the info values and the plant's internal state (every state
entry and the amplifier's voltage) finite; an episode terminates exactly when ``info["failure"]``
names a physical failure. The counts are printed; the exit status is 1 if any check failed.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from collections import Counter
from dataclasses import dataclass, field, fields, replace
from typing import Any

import gymnasium as gym
import numpy as np

import dea_gym  # noqa: F401  registers the env
from dea_gym.envs import failure_name
from dea_gym.physics.model import FAILURES
from dea_gym.plant import DEFAULT_RANGES, PROFILES, Randomization

STRESS_RANGES = {
    **DEFAULT_RANGES,
    "mu": (0.7, 1.3),
    "eps": (0.8, 1.2),
    "M": (0.8, 1.2),
    "c": (0.5, 1.5),
    "visco_mu": (0.5, 1.5),
    "visco_tau": (0.5, 2.0),
    "sensor_noise": (0.5, 2.0),
    "amp_bandwidth": (0.5, 2.0),
}
"""Scale ranges of the soak's plants around the calibrated twin: the env's defaults, wider for the
dynamics (the geometry keeps its default spread: the field at 10 kV at rest, 85 MV/m, stays below
the twin's breakdown field, 90 MV/m)."""
LOW_BREAKDOWN_SHARE = 0.1
LOW_BREAKDOWN_FIELD = 80e6
"""A share of the plants breaks down at 80 MV/m (the twin: 90 MV/m): 9.4 kV at rest."""
SOFT_SHARE = 0.1
SOFT_SCALE = (0.03, 0.12)
"""A share of the plants has its moduli scaled by this and no breakdown: full voltage stretches it
until Part B goes slack (loss of tension)."""
SEGMENT = 50
"""Mean length of an action segment, steps."""


class RandomActions:
    """Actions for ``n`` envs, in segments of random kind and length (see the module docstring)."""

    KINDS = ("uniform", "hold", "bang-bang", "beyond", "full")
    WEIGHTS = (0.4, 0.4, 0.06, 0.1, 0.04)
    """How often each kind of segment comes: mostly harmless, so that most episodes run long."""

    def __init__(self, rng: np.random.Generator, n: int) -> None:
        self.rng, self.n = rng, n
        self.kind = np.zeros(n, dtype=np.int64)
        self.left = np.zeros(n, dtype=np.int64)
        self.level = np.zeros(n)
        self.period = np.ones(n, dtype=np.int64)
        self.k = np.zeros(n, dtype=np.int64)

    def restart(self, mask: np.ndarray | bool = True) -> None:
        """Start a new segment for the envs of ``mask`` (at a new episode)."""
        self.left[mask] = 0

    def __call__(self) -> np.ndarray:
        rng, renew = self.rng, self.left <= 0
        if renew.any():
            m = int(renew.sum())
            self.kind[renew] = rng.choice(len(self.KINDS), size=m, p=self.WEIGHTS)
            self.left[renew] = rng.geometric(1.0 / SEGMENT, size=m)
            self.level[renew] = rng.uniform(-1.0, 1.0, size=m)
            self.period[renew] = rng.integers(2, 17, size=m)
            self.k[renew] = 0
        u = rng.uniform(-1.0, 1.0, size=self.n)
        bang = np.where((self.k // self.period) % 2 == 0, 1.0, -1.0)
        a = np.choose(self.kind, [u, self.level, bang, 3.0 * u, np.ones(self.n)])
        self.left -= 1
        self.k += 1
        return a


@dataclass
class Counts:
    """What a soak saw. ``non_finite``: steps with a non-finite observation, reward, info value or
    plant state entry; ``outside_space``: observations outside the observation space;
    ``unflagged``: steps that terminated without ``info["failure"]`` or failed without terminating."""

    steps: int = 0
    episodes: int = 0
    failures: Counter = field(default_factory=Counter)
    non_finite: int = 0
    outside_space: int = 0
    unflagged: int = 0
    seconds: float = 0.0

    def to_dict(self) -> dict[str, Any]:
        return {
            f.name: dict(getattr(self, f.name)) if f.name == "failures" else getattr(self, f.name) for f in fields(self)
        }

    @property
    def ok(self) -> bool:
        return self.non_finite == self.outside_space == self.unflagged == 0

    def describe(self, what: str) -> str:
        failures = ", ".join(f"{kind} {self.failures[kind]:,}" for kind in FAILURES)
        return (
            f"{what}: {self.steps:,} steps, {self.episodes:,} episodes; failures: {failures}; "
            f"non-finite {self.non_finite:,}; outside the observation space {self.outside_space:,}; "
            f"failures not ending their episode {self.unflagged:,}; {self.seconds:.0f} s"
        )


def soak_plants(n: int, rng: np.random.Generator) -> list[tuple[str, Any]]:
    """``n`` plants around the calibrated twin: ``(kind, PlantConfig)``."""
    twin, stress = PROFILES["twin"], Randomization(STRESS_RANGES)
    plants = []
    for _ in range(n):
        config, kind, u = stress.sample(twin, rng), "stressed", rng.uniform()
        if u < SOFT_SHARE:
            s = rng.uniform(*SOFT_SCALE)
            m = config.membrane
            config = replace(
                config,
                breakdown_field=math.inf,
                membrane=m.replace(mu=m.mu * s, visco_mu=tuple(v * s for v in m.visco_mu)),
            )
            kind = "soft"
        elif u < SOFT_SHARE + LOW_BREAKDOWN_SHARE:
            config, kind = replace(config, breakdown_field=LOW_BREAKDOWN_FIELD), "low breakdown"
        plants.append((kind, config))
    return plants


def _state_finite(plant) -> bool:
    return all(np.all(np.isfinite(s)) for s in plant.state) and bool(np.all(np.isfinite(plant.voltage)))


def soak_scalar(steps: int, n_plants: int, seed: int = 0) -> Counts:
    """``steps`` random-action steps of the scalar env over ``n_plants`` soak plants."""
    counts, start = Counts(), time.perf_counter()
    rng = np.random.default_rng(seed)
    for i, (_, config) in enumerate(soak_plants(n_plants, rng)):
        env = gym.make("DEAActuator-v0", task="train", plant=config, randomize=False)
        space, plant_env = env.observation_space, env.unwrapped
        actions = RandomActions(np.random.default_rng([seed, i]), 1)
        env.reset(seed=seed * 1000 + i)
        counts.episodes += 1
        share = steps // n_plants + (i < steps % n_plants)
        for _ in range(share):
            obs, reward, terminated, truncated, info = env.step(actions().astype(np.float32))
            counts.steps += 1
            values = (reward, info["t"], info["x"], info["x_meas"], info["x_ref"], info["voltage"])
            if not (
                np.all(np.isfinite(obs)) and all(math.isfinite(v) for v in values) and _state_finite(plant_env.plant)
            ):
                counts.non_finite += 1
            counts.outside_space += not space.contains(obs)
            failure = failure_name(info["failure"])
            counts.unflagged += terminated != (failure is not None) or (failure is not None and failure not in FAILURES)
            if terminated:
                counts.failures[failure] += 1
            if terminated or truncated:
                env.reset()
                actions.restart()
                counts.episodes += 1
        env.close()
    counts.seconds = time.perf_counter() - start
    return counts


def soak_vector(num_envs: int, steps: int, seed: int = 0) -> Counts:
    """``steps`` random-action steps of the vector env with ``num_envs`` sub-envs (the default
    randomised twin); ``Counts.steps`` counts sub-env steps."""
    counts, start = Counts(), time.perf_counter()
    envs = gym.make_vec("DEAActuator-v0", num_envs=num_envs, vectorization_mode="vector_entry_point")
    high = envs.single_observation_space.high
    actions = RandomActions(np.random.default_rng([seed, 1_000_000]), num_envs)
    envs.reset(seed=seed)
    counts.episodes = num_envs
    for _ in range(steps):
        obs, reward, terminated, truncated, info = envs.step(actions()[:, None].astype(np.float32))
        counts.steps += num_envs
        finite = np.isfinite(obs).all(axis=1) & np.isfinite(reward)
        for key in ("t", "x", "x_meas", "x_ref", "voltage"):
            finite &= np.isfinite(info[key])
        for s in (*envs.plant.state, envs.plant.voltage):
            finite &= np.isfinite(s)
        counts.non_finite += int(np.sum(~finite))
        counts.outside_space += int(np.sum((np.abs(obs) > high).any(axis=1) | (obs.dtype != np.float32)))
        codes = info["failure"]
        counts.unflagged += int(np.sum(terminated != (codes != 0)))
        counts.failures.update(failure_name(code) for code in codes[terminated])
        ended = terminated | truncated
        counts.episodes += int(np.sum(ended))  # each ended episode is followed by the next (autoreset)
        actions.restart(ended)
    counts.episodes -= int(np.sum(terminated | truncated))  # those that ended on the last step have no next one
    envs.close()
    counts.seconds = time.perf_counter() - start
    return counts


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--scalar-steps", type=int, default=1_000_000, help="steps of the scalar env in all (default 10^6)"
    )
    parser.add_argument(
        "--plants", type=int, default=100, help="randomised twin plants of the scalar part (default 100)"
    )
    parser.add_argument("--vector-envs", type=int, default=1024, help="sub-envs of the vector env (default 1024)")
    parser.add_argument("--vector-steps", type=int, default=10_000, help="steps of the vector env (default 10^4)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", action="store_true", help="print the counts as JSON")
    args = parser.parse_args(argv)
    scalar = soak_scalar(args.scalar_steps, args.plants, args.seed)
    vector = soak_vector(args.vector_envs, args.vector_steps, args.seed)
    if args.json:
        print(
            json.dumps(
                {"scalar": scalar.to_dict(), "vector": vector.to_dict(), "ok": scalar.ok and vector.ok}, indent=2
            )
        )
    else:
        print(scalar.describe(f"scalar env, {args.plants} plants"))
        print(vector.describe(f"vector env, N = {args.vector_envs}, {args.vector_steps:,} steps"))
        print("all checks passed" if scalar.ok and vector.ok else "CHECKS FAILED")
    return 0 if scalar.ok and vector.ok else 1


if __name__ == "__main__":
    sys.exit(main())
