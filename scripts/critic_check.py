"""Does a trained SAC or TD3 critic value the returns the env gives? A diagnostic of from-scratch runs.

For the model ``best.zip`` of a ``dea-gym train`` run (or any SB3 SAC/TD3 zip of this env), reads
the actor and the critic's weights without unpickling anything (:mod:`baselines.rl.loading`) and
compares the critic's ``min(Q1, Q2)(s, a)`` with the discounted return that followed (over
``--horizon`` periods; the model's own ``gamma``, so the tail left out is ``gamma^horizon`` of it):

1. on the policy's own trajectories: ``--envs`` sub-envs of the training plant for ``--steps`` periods;
2. on the paper's feedforward (Eq. (2) with the public model) on ``triangle-1``, ``sine-0.5hz`` and
   ``stair``: the good tracking a from-scratch agent should learn. Printed: the return, the
   critic's value of the feedforward's action, its value of the policy's action in the same states,
   and the share of states in which it rates the feedforward's action higher.

Every episode is a validation episode (:func:`dea_gym.seeds.rl_validation_seeds`), never a test one.

    python scripts/critic_check.py runs/tuning/td3/DEAActuator-v0__td3__0__1798065300/best.zip --algo td3
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from baselines.rl.agent import ACTION_HIGH, ACTION_LOW
from baselines.rl.inference import ACTIVATIONS
from baselines.rl.loading import activation_of, load_policy, read_sb3_zip
from baselines.rl.residual import feedforward_actions
from dea_gym.envs.dea_actuator import N_OBS, DEAActuatorEnv
from dea_gym.envs.sb3 import SB3VecEnv
from dea_gym.plant import profile_model
from dea_gym.seeds import rl_validation_seeds

TASKS = ("triangle-1", "sine-0.5hz", "stair")


class Critic:
    """``min(Q1, Q2)`` of an SB3 SAC/TD3 critic from its ``state_dict`` (``critic.qf0``, ``critic.qf1``)."""

    def __init__(self, state: dict, activation: str) -> None:
        self.act = ACTIVATIONS[activation]
        self.nets = []
        for q in ("qf0", "qf1"):
            keys = sorted({k.rsplit(".", 1)[0] for k in state if k.startswith(f"critic.{q}.")},
                          key=lambda k: int(k.rsplit(".", 1)[1]))  # fmt: skip
            self.nets.append([(state[f"{k}.weight"].numpy(), state[f"{k}.bias"].numpy()) for k in keys])

    def __call__(self, obs: np.ndarray, actions: np.ndarray) -> np.ndarray:
        values = []
        for layers in self.nets:
            h = np.concatenate([obs, actions], axis=1).astype(np.float64)
            for i, (w, b) in enumerate(layers):
                h = h @ w.T + b
                if i < len(layers) - 1:
                    h = self.act(h)
            values.append(h[:, 0])
        return np.minimum(*values)


def returns(rewards: np.ndarray, gamma: float, horizon: int) -> np.ndarray:
    """The discounted return over ``horizon`` periods from each period that has them (axis 0)."""
    weights = gamma ** np.arange(horizon)
    return np.array([np.tensordot(weights, rewards[t : t + horizon], axes=1) for t in range(len(rewards) - horizon)])


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("model", type=Path, help="an SB3 SAC or TD3 zip (a run's best.zip)")
    parser.add_argument("--algo", required=True, choices=("sac", "td3"))
    parser.add_argument("--plant", default="twin", help="the plant it trained on")
    parser.add_argument("--envs", type=int, default=64)
    parser.add_argument("--steps", type=int, default=1200)
    parser.add_argument("--horizon", type=int, default=300)
    args = parser.parse_args(argv)
    if not 0 < args.horizon < args.steps:
        parser.error(f"--horizon must be in (0, --steps); got {args.horizon}")
    document, state = read_sb3_zip(args.model)
    policy = load_policy(args.model, args.algo, (N_OBS,), ACTION_LOW, ACTION_HIGH)
    critic = Critic(state, activation_of(document, args.algo, args.model))
    gamma = float(document["gamma"])
    seeds = rl_validation_seeds(len(TASKS) + 1)

    env = SB3VecEnv(args.envs, plant=args.plant)
    env.seed(seeds[0])
    obs = env.reset()
    rows = []
    for _ in range(args.steps):
        action = policy(obs)
        next_obs, reward, done, _ = env.step(action)
        rows.append((obs, action, reward, done))
        obs = next_obs
    o, a, r, d = (np.array([row[i] for row in rows]) for i in range(4))
    n = args.steps - args.horizon
    g = returns(r, gamma, args.horizon)
    whole = ~np.array([d[t : t + args.horizon - 1].any(axis=0) for t in range(n)])  # no episode end inside
    q = critic(o[:n].reshape(-1, N_OBS), a[:n].reshape(-1, 1)).reshape(n, args.envs)
    print(f"{args.model} (gamma {gamma}, returns over {args.horizon} periods)")
    print(
        f"its policy, {args.envs} envs x {args.steps} periods on {args.plant}: mean action {a.mean():+.3f} "
        f"({(a <= -0.99).mean():.0%} at 0 V), mean reward {r.mean():.2f}; return {g[whole].mean():.1f}, "
        f"critic {q[whole].mean():.1f}, correlation {np.corrcoef(g[whole], q[whole])[0, 1]:.2f}"
    )
    print(
        "| feedforward on | return | critic Q(s, a_ff) | critic Q(s, pi(s)) | states where Q(s, a_ff) > Q(s, pi(s)) |"
    )
    print("|---|---|---|---|---|")
    for task, seed in zip(TASKS, seeds[1:], strict=True):
        scalar = DEAActuatorEnv(task=task, plant=args.plant, randomize=True)
        obs, _ = scalar.reset(seed=seed)
        observed, rewards = [], []
        actions = feedforward_actions(scalar.task, scalar.dt, profile_model(args.plant))
        for action in actions[: scalar.max_episode_steps]:
            observed.append(obs)
            obs, reward, terminated, truncated, _ = scalar.step(np.array([action], dtype=np.float32))
            rewards.append(reward)
            if terminated or truncated:
                break
        m = len(rewards) - args.horizon
        states = np.array(observed[:m])
        q_ff = critic(states, actions[:m, None])
        q_pi = critic(states, policy(states))
        g = returns(np.array(rewards), gamma, args.horizon)
        print(f"| {task} | {g.mean():.1f} | {q_ff.mean():.1f} | {q_pi.mean():.1f} | {(q_ff > q_pi).mean():.0%} |")


if __name__ == "__main__":
    main()
