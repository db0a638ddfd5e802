"""Training speed of SB3 on dea-gym, side by side in one run: env-steps per second of ``model.learn``
(rollouts and gradient steps, validation left out) for PPO, SAC and TD3 on

- ``new``: the batched env, as ``dea-gym train`` runs it (``SB3VecEnv(n_envs)`` and the packaged
  YAML's settings, ``baselines/rl/hyperparams/<algo>.yml``);
- ``old, same ratio``: ``DummyVecEnv`` of 4 scalar envs, the same settings and the same ratio of
  gradient steps to env steps (off-policy: ``train_freq``/``gradient_steps`` rescaled; PPO: one
  minibatch a rollout, ``n_steps = batch_size / 4``): what batching the env alone gains;
- ``old, old settings``: what ``dea-gym train`` ran before (``make_vec_env`` of scalar envs and
  the previous YAMLs: PPO 4 envs, ``n_steps`` 1024, batch 256, 10 epochs; SAC/TD3 1 env,
  ``train_freq`` 4, ``gradient_steps`` 2, batch 256);
- ``Pendulum-v1``: SB3 on Gymnasium's Pendulum-v1 (``DummyVecEnv`` of ``n_envs``) with the new settings.

Each line: a warm-up (past ``learning_starts``, one PPO iteration), then whole ``learn`` calls until
``--duration`` seconds have passed; its env steps and gradient steps are counted from the model.

    python scripts/bench_train_speed.py [--duration 8] [--algos ppo,sac,td3] [--json PATH]
"""

from __future__ import annotations

import argparse
import json
import math
import time
from dataclasses import asdict, dataclass
from typing import Any

import gymnasium as gym
import torch
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv, VecNormalize

import dea_gym  # noqa: F401 - registers DEAActuator-v0
from baselines.rl.envs import make_training_env
from baselines.rl.hyperparams import ENV_ID, Hyperparams, load_hyperparams
from dea_gym.physics import jit

OLD_SETTINGS = {
    "ppo": (4, {"n_steps": 1024, "batch_size": 256, "n_epochs": 10}),
    "sac": (1, {"train_freq": 4, "gradient_steps": 2, "batch_size": 256, "learning_starts": 3000}),
    "td3": (1, {"train_freq": 4, "gradient_steps": 2, "batch_size": 256, "learning_starts": 3000}),
}
"""``n_envs`` and the settings that differed in the YAMLs before the batched path."""


@dataclass
class Line:
    algo: str
    path: str
    n_envs: int
    env_steps_per_s: float
    gradient_steps_per_env_step: float
    env_steps: int
    seconds: float


def gradient_steps(model: Any) -> int:
    """Gradient steps so far (PPO counts epochs in ``_n_updates``: times its minibatches)."""
    if type(model).__name__ == "PPO":
        return model._n_updates * math.ceil(model.n_steps * model.n_envs / model.batch_size)
    return model._n_updates


def measure(hp: Hyperparams, env: VecEnv, kwargs: dict[str, Any], duration: float, path: str) -> Line:
    model = hp.algorithm_class()(env=env, seed=0, device="cpu", verbose=0, **kwargs)
    # a learn call: one PPO iteration, or 8 off-policy rounds of train_freq steps and gradient_steps
    chunk = (
        model.n_steps * env.num_envs
        if type(model).__name__ == "PPO"
        else env.num_envs * int(model.train_freq.frequency) * 8
    )
    model.learn(total_timesteps=max(chunk, getattr(model, "learning_starts", 0) + chunk))
    steps0, grads0, start = model.num_timesteps, gradient_steps(model), time.perf_counter()
    while time.perf_counter() - start < duration:
        model.learn(total_timesteps=chunk, reset_num_timesteps=False)
    seconds = time.perf_counter() - start
    steps = model.num_timesteps - steps0
    env.close()
    return Line(
        hp.algo, path, env.num_envs, steps / seconds, (gradient_steps(model) - grads0) / steps, steps, round(seconds, 2)
    )


def _normalized(hp: Hyperparams, env: VecEnv) -> VecEnv:
    return VecNormalize(env, **hp.normalize) if hp.normalize is not None else env


def same_ratio(hp: Hyperparams, n_envs: int) -> dict[str, Any]:
    """The YAML's settings for ``n_envs`` envs with its ratio of gradient steps to env steps."""
    kwargs = dict(hp.kwargs)
    if hp.base_algo == "ppo":
        kwargs["n_steps"] = max(kwargs["batch_size"] // n_envs, 1)
        return kwargs
    ratio = kwargs.get("gradient_steps", 1) / (kwargs.get("train_freq", 1) * hp.n_envs)
    if ratio * n_envs >= 1:
        kwargs["train_freq"], kwargs["gradient_steps"] = 1, round(ratio * n_envs)
    else:
        kwargs["train_freq"], kwargs["gradient_steps"] = round(1 / (ratio * n_envs)), 1
    return kwargs


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=8.0, help="seconds of timed learning per line")
    parser.add_argument("--algos", default="ppo,sac,td3")
    parser.add_argument("--json", help="also write the lines as JSON")
    args = parser.parse_args()
    torch.set_num_threads(1)  # as dea-gym train (--threads 1 --env-threads 1)
    if jit.ENABLED:
        jit.numba.set_num_threads(1)
    scalar = {"task": "train", "randomize": True}
    lines = []
    print(f"{'algo':<5} {'path':<34} {'n_envs':>6} {'env-steps/s':>12} {'grad/env step':>14}")
    for algo in args.algos.split(","):
        hp = load_hyperparams(algo)
        n_old, old = OLD_SETTINGS[algo]
        runs = [
            ("new: SB3VecEnv", lambda hp=hp: make_training_env(hp, scalar), hp.kwargs),
            (
                "old, same ratio: DummyVecEnv",
                lambda hp=hp: _normalized(hp, make_vec_env(ENV_ID, n_envs=4, env_kwargs=scalar)),
                same_ratio(hp, 4),
            ),
            (
                "old, old settings: DummyVecEnv",
                lambda n_old=n_old: make_vec_env(ENV_ID, n_envs=n_old, env_kwargs=scalar),
                hp.kwargs | old,
            ),
            (
                "Pendulum-v1: DummyVecEnv",
                lambda hp=hp: _normalized(hp, DummyVecEnv([lambda: gym.make("Pendulum-v1")] * hp.n_envs)),
                hp.kwargs,
            ),
        ]
        group = []
        for path, make, kwargs in runs:
            line = measure(hp, make(), kwargs, args.duration, path)
            group.append(line)
            print(
                f"{algo:<5} {path:<34} {line.n_envs:>6} {line.env_steps_per_s:>12,.0f} "
                f"{line.gradient_steps_per_env_step:>14.5f}",
                flush=True,
            )
        new = group[0].env_steps_per_s
        print(
            f"{algo:<5} new / old same ratio {new / group[1].env_steps_per_s:.1f}x, "
            f"new / old settings {new / group[2].env_steps_per_s:.1f}x, "
            f"new / Pendulum-v1 {new / group[3].env_steps_per_s:.2f}x",
            flush=True,
        )
        lines += group
    if args.json:
        with open(args.json, "w") as f:
            json.dump([asdict(line) for line in lines], f, indent=2)


if __name__ == "__main__":
    main()
