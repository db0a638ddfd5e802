"""The residual agent's action: the paper's feedforward plus a scaled policy correction.

:class:`FeedforwardResidual` computes the feedforward actions of a reference once per episode
(:func:`baselines.feedforward.feedforward_voltages`), shows the policy the reference, the
feedforward it corrects and the slow part of the measured error, and turns a policy
action into the env's action, ``clip(a_ff[k] + scale * a_policy, -1, 1)``. :class:`ResidualWrapper`
uses it in training and :class:`baselines.rl.agent.SB3Agent` uses it in evaluation, so both act alike.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from baselines.feedforward import feedforward_voltages
from dea_gym.envs.dea_actuator import (
    ERROR_SCALE,
    N_OBS,
    OBS_MEASURED,
    OBS_REFERENCE,
    X_SCALE,
    voltage_to_action,
)
from dea_gym.physics.params import MembraneParams
from dea_gym.tasks import Trajectory

FEATURES = (
    "reference now and 1, 2, 5, 10, 20, 50 ms ahead (the env's scaling)",
    "previous action",
    "feedforward action of the coming period",
    "feedforward action 1, 5 and 20 periods ahead minus now, x10",
    "measured tracking error, low-passed (0.1 s), in 10 um",
)
"""What a residual policy sees. Not the raw measurement: the twin's sensor noise (3.5 um rms) would
pass straight into the correction; the low-passed error keeps the slow drift the feedforward misses."""
REFERENCE_SLICE = slice(OBS_REFERENCE, N_OBS)
"""Entries of the env's observation the residual policy keeps: the reference, its preview, the previous action."""
FF_PREVIEW = (1, 5, 20)
"""Periods ahead at which the feedforward's change is shown."""
FF_PREVIEW_GAIN = 10.0
"""Scale of the feedforward's changes (a 5 Hz full-range sine changes the action by ~0.03 per period)."""
ERROR_LOWPASS = 0.1
"""Time constant of the error's low-pass, s."""
FEATURE_LIMIT = 10.0
"""Bound of the extra features (an error of 100 um)."""
N_FEATURES = 8 + 1 + len(FF_PREVIEW) + 1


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
        self._ff = voltage_to_action(volts)
        self._k = 0
        self._error_lp = 0.0
        self._lp_gain = dt / (ERROR_LOWPASS + dt)

    def observe(self, obs: np.ndarray) -> np.ndarray:
        """The policy's input (:data:`FEATURES`) from the env's observation ``obs``; call once per period."""
        error = (obs[OBS_REFERENCE] - obs[OBS_MEASURED]) * X_SCALE / ERROR_SCALE
        self._error_lp += self._lp_gain * (error - self._error_lp)
        last = len(self._ff) - 1
        now = self._ff[min(self._k, last)]
        ahead = [FF_PREVIEW_GAIN * (self._ff[min(self._k + n, last)] - now) for n in FF_PREVIEW]
        extra = np.clip([now, *ahead, self._error_lp], -FEATURE_LIMIT, FEATURE_LIMIT)
        return np.concatenate([obs[REFERENCE_SLICE], extra]).astype(np.float32)

    def act(self, policy_action: np.ndarray) -> np.ndarray:
        """The env action for ``policy_action``; advances to the next period."""
        a = self._ff[min(self._k, len(self._ff) - 1)] + self.scale * np.asarray(policy_action, dtype=np.float64)
        self._k += 1
        return np.clip(a, -1.0, 1.0).astype(np.float32)


def residual_observation_space(space: spaces.Box) -> spaces.Box:
    """The space of :meth:`FeedforwardResidual.observe` for the env's observation ``space``."""
    bound = np.full(N_FEATURES - 8, FEATURE_LIMIT)
    low = np.concatenate([space.low[REFERENCE_SLICE], -bound]).astype(np.float32)
    return spaces.Box(low, np.concatenate([space.high[REFERENCE_SLICE], bound]).astype(np.float32), dtype=np.float32)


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
