"""The residual agent's action: the paper's feedforward plus a scaled policy correction.

:class:`FeedforwardResidual` computes the feedforward actions of a reference once per episode
(:func:`baselines.feedforward.feedforward_voltages`), appends the current one and the measured
tracking error to the observation (so the policy knows what it corrects) and turns a policy
action into the env's action, ``clip(a_ff[k] + scale * a_policy, -1, 1)``. :class:`ResidualWrapper` uses it in training and
:class:`baselines.rl.agent.SB3Agent` uses it in evaluation, so both act alike.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from baselines.feedforward import feedforward_voltages
from dea_gym.envs.dea_actuator import ERROR_SCALE, X_SCALE
from dea_gym.physics.params import MembraneParams
from dea_gym.plant import V_MAX
from dea_gym.tasks import Trajectory

EXTRA_FEATURES = ("feedforward action", "error", "error low-pass", "measured step")
"""What a residual policy sees besides the env's observation."""
ERROR_LOWPASS = 0.05
"""Time constant of the error's low-pass, s (a memory of the slow creep the feedforward misses)."""
STEP_SCALE = 1e-6
"""Unit of the measured step feature, m (the 5 Hz sine moves at most 1.7 um per 1 ms period)."""
FEATURE_LIMIT = 10.0
"""Bound of the extra features (errors of 100 um); the feedforward action is in [-1, 1] anyway."""


class FeedforwardResidual:
    """Feedforward actions of one episode and the residual arithmetic around them."""

    def __init__(self, scale: float) -> None:
        if not 0.0 < scale <= 2.0:
            raise ValueError(f"residual_scale must be in (0, 2]; got {scale!r}")
        self.scale = float(scale)
        self._ff = np.zeros(1)
        self._k = 0
        self._error_lp = 0.0
        self._lp_gain = 1.0

    def reset(self, task: Trajectory, dt: float, params: MembraneParams) -> None:
        """Compute the feedforward of ``task`` with the public model ``params`` (Eq. (2))."""
        volts, _ = feedforward_voltages(task, dt, task.steps(dt), params)
        self._ff = np.clip(2.0 * volts / V_MAX - 1.0, -1.0, 1.0)
        self._k = 0
        self._error_lp = 0.0
        self._lp_gain = dt / (ERROR_LOWPASS + dt)

    def observe(self, obs: np.ndarray) -> np.ndarray:
        """``obs`` with :data:`EXTRA_FEATURES` appended: the feedforward action of the coming period,
        the measured tracking error and its low-pass in units of 10 um, and the measured step in um."""
        error = (obs[2] - obs[0]) * X_SCALE / ERROR_SCALE
        self._error_lp += self._lp_gain * (error - self._error_lp)
        step = (obs[0] - obs[1]) * X_SCALE / STEP_SCALE
        extra = np.clip([self._ff[min(self._k, len(self._ff) - 1)], error, self._error_lp, step], -FEATURE_LIMIT, FEATURE_LIMIT)
        return np.concatenate([obs, extra]).astype(np.float32)

    def act(self, policy_action: np.ndarray) -> np.ndarray:
        """The env action for ``policy_action``; advances to the next period."""
        a = self._ff[min(self._k, len(self._ff) - 1)] + self.scale * np.asarray(policy_action, dtype=np.float64)
        self._k += 1
        return np.clip(a, -1.0, 1.0).astype(np.float32)


def residual_observation_space(space: spaces.Box) -> spaces.Box:
    """The env's observation space with the :data:`EXTRA_FEATURES` appended."""
    bound = np.full(len(EXTRA_FEATURES), FEATURE_LIMIT)
    low = np.concatenate([space.low, -bound]).astype(np.float32)
    return spaces.Box(low, np.concatenate([space.high, bound]).astype(np.float32), dtype=np.float32)


def start_at_feedforward(model: Any) -> None:
    """Zero the last layer of an SB3 policy's action mean, so that before training the residual
    agent acts exactly as the feedforward (a zero correction) instead of a random offset."""
    import torch
    from torch import nn

    policy = model.policy
    if hasattr(policy, "action_net"):  # PPO
        heads = [policy.action_net]
    else:  # SAC (actor.mu is the Linear head), TD3 (actor.mu ends Linear, Tanh; it also has a target)
        actors = [policy.actor] + ([policy.actor_target] if hasattr(policy, "actor_target") else [])
        heads = [[m for m in actor.mu.modules() if isinstance(m, nn.Linear)][-1] for actor in actors]
    with torch.no_grad():
        for head in heads:
            head.weight.zero_()
            head.bias.zero_()


class ResidualWrapper(gym.Wrapper):
    """``DEAActuator-v0`` seen by a residual policy: observation + feedforward action, action = correction."""

    def __init__(self, env: gym.Env, residual_scale: float) -> None:
        super().__init__(env)
        self.residual = FeedforwardResidual(residual_scale)
        self.observation_space = residual_observation_space(env.observation_space)

    def reset(self, **kwargs: Any):
        obs, info = self.env.reset(**kwargs)
        base = self.env.unwrapped
        self.residual.reset(base.task, base.dt, base.public_params)
        return self.residual.observe(obs), info

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(self.residual.act(action))
        return self.residual.observe(obs), reward, terminated, truncated, info
