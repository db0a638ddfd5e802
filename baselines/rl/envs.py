"""The training envs of ``dea-gym train``: the batched env for SB3, its residual view, VecNormalize.

:func:`make_training_env` builds ``SB3VecEnv(n_envs)`` (:mod:`dea_gym.envs.sb3`: every sub-env in
one batched plant), wrapped in :class:`ResidualVecEnv` for a residual algorithm and in SB3's
``VecNormalize`` when the hyperparameters ask for it (``normalize``, rl-zoo3's key).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from stable_baselines3.common.vec_env import VecEnv, VecEnvWrapper, VecNormalize

from baselines.feedforward import feedforward_voltages
from baselines.rl.hyperparams import Hyperparams
from baselines.rl.residual import (
    ERROR_LOWPASS,
    FEATURE_LIMIT,
    FF_PREVIEW,
    FF_PREVIEW_GAIN,
    REFERENCE_SLICE,
    FeedforwardResidual,
    residual_observation_space,
)
from dea_gym.envs.dea_actuator import ERROR_SCALE, OBS_MEASURED, OBS_REFERENCE, X_SCALE, voltage_to_action
from dea_gym.envs.sb3 import SB3VecEnv


class ResidualVecEnv(VecEnvWrapper):
    """:class:`baselines.rl.residual.ResidualWrapper` for a whole :class:`SB3VecEnv`: the residual
    features and actions of every sub-env in array operations, with the same numbers as N wrapped
    scalar envs. Each sub-env's feedforward is computed once per episode from its reference, as
    :meth:`FeedforwardResidual.reset` does, into a row of one array (padded with its last value,
    which is what ``min(k, last)`` reads past the end)."""

    def __init__(self, venv: SB3VecEnv, residual_scale: float) -> None:
        super().__init__(venv, observation_space=residual_observation_space(venv.observation_space))
        self.scale = FeedforwardResidual(residual_scale).scale  # checks the scale
        n = venv.num_envs
        self._vector = venv.venv
        self._ff = np.zeros((n, 1))
        self._last = np.zeros(n, dtype=np.int64)
        self._k = np.zeros(n, dtype=np.int64)
        self._error_lp = np.zeros(n, dtype=np.float32)  # float32, as the scalar arithmetic's is
        self._lp_gain = self._vector.dt / (ERROR_LOWPASS + self._vector.dt)

    def _begin(self, rows: np.ndarray) -> None:
        """New episodes of sub-envs ``rows``: their feedforward, from the start."""
        template, dt = self._vector.template, self._vector.dt
        ffs = []
        for i in rows:
            task = self._vector.tasks[i]
            volts, _ = feedforward_voltages(task, dt, task.steps(dt), template.public_params)
            ffs.append(voltage_to_action(volts))
        width = max([self._ff.shape[1], *(len(f) for f in ffs)])
        if width > self._ff.shape[1]:
            self._ff = np.concatenate(
                [self._ff, np.repeat(self._ff[:, -1:], width - self._ff.shape[1], axis=1)], axis=1
            )
        for i, f in zip(rows, ffs, strict=True):
            self._ff[i, : len(f)] = f
            self._ff[i, len(f) :] = f[-1]
        self._last[rows] = self._ff.shape[1] - 1
        self._k[rows] = 0
        self._error_lp[rows] = 0.0

    def _observe(self, obs: np.ndarray, rows: np.ndarray) -> np.ndarray:
        """:meth:`FeedforwardResidual.observe` of sub-envs ``rows`` (``obs``: one row each)."""
        error = (obs[:, OBS_REFERENCE] - obs[:, OBS_MEASURED]) * X_SCALE / ERROR_SCALE
        self._error_lp[rows] += self._lp_gain * (error - self._error_lp[rows])
        at, ff, last = np.arange(len(rows)), self._ff[rows], self._last[rows]
        now = ff[at, np.minimum(self._k[rows], last)]
        ahead = [FF_PREVIEW_GAIN * (ff[at, np.minimum(self._k[rows] + n, last)] - now) for n in FF_PREVIEW]
        extra = np.clip(np.stack([now, *ahead, self._error_lp[rows]], axis=1), -FEATURE_LIMIT, FEATURE_LIMIT)
        return np.concatenate([obs[:, REFERENCE_SLICE], extra], axis=1).astype(np.float32)

    def reset(self) -> np.ndarray:
        obs = self.venv.reset()
        rows = np.arange(self.num_envs)
        self._begin(rows)
        return self._observe(obs, rows)

    def step_async(self, actions: np.ndarray) -> None:
        now = self._ff[np.arange(self.num_envs), np.minimum(self._k, self._last)]
        a = now + self.scale * np.asarray(actions, dtype=np.float64).reshape(self.num_envs)
        self._k += 1
        self.venv.step_async(np.clip(a, -1.0, 1.0).astype(np.float32).reshape(self.num_envs, 1))

    def step_wait(self):
        obs, rewards, dones, infos = self.venv.step_wait()
        done = np.flatnonzero(dones)
        if done.size:  # the last observation with the ending episode's feedforward, then the next episode's
            last = self._observe(np.stack([infos[i]["terminal_observation"] for i in done]), done)
            for j, i in enumerate(done):
                infos[i]["terminal_observation"] = last[j]
            self._begin(done)
        return self._observe(obs, np.arange(self.num_envs)), rewards, dones, infos


def make_training_env(hp: Hyperparams, env_kwargs: dict[str, Any], n_envs: int | None = None) -> VecEnv:
    """``SB3VecEnv(n_envs or hp.n_envs, **env_kwargs)``, residual and normalised as ``hp`` says."""
    env: VecEnv = SB3VecEnv(n_envs or hp.n_envs, **env_kwargs)
    if hp.residual_scale is not None:
        env = ResidualVecEnv(env, hp.residual_scale)
    if hp.normalize is not None:
        env = VecNormalize(env, **hp.normalize)
    return env
