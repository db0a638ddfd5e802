"""The training envs of ``dea-gym train``: the batched env for SB3, its residual view, VecNormalize.

:func:`make_training_env` builds ``SB3VecEnv(n_envs)`` (:mod:`dea_gym.envs.sb3`: every sub-env in
one batched plant; :class:`ProfileMix` of several for several plant profiles) and wraps it, as the
hyperparameters say, in :class:`SensorOffset` (``sensor_offset``: training episodes whose sensor
reads off by a constant), :class:`ResidualVecEnv` (a residual algorithm), the ``vec_env_wrapper``
classes (rl-zoo3's key; :class:`FailureCost` for SAC and TD3) and SB3's ``VecNormalize``
(``normalize``, rl-zoo3's key). The wrappers change what the learner sees and is paid, never the
plant: validation and the benchmark run the plain env.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from stable_baselines3.common.vec_env import VecEnv, VecEnvWrapper, VecNormalize

from baselines.latency import tare_periods
from baselines.rl.hyperparams import Hyperparams
from baselines.rl.residual import (
    TARE_STREAM,
    ResidualRows,
    check_sensor_zero,
    feedforward_actions,
    residual_observation_space,
)
from dea_gym.envs.core import ERROR_COST_CAP, X_SCALE
from dea_gym.envs.dea_actuator import OBS_MEASURED, OBS_MEASURED_PREV
from dea_gym.envs.sb3 import BatchedVecEnv, SB3VecEnv


class ResidualVecEnv(VecEnvWrapper):
    """:class:`baselines.rl.residual.ResidualWrapper` for a whole :class:`SB3VecEnv` (or a
    :class:`ProfileMix`, or a wrapper of either): the residual features and actions of every sub-env
    through one :class:`ResidualRows`, the arithmetic that a wrapped scalar env runs on a single
    row, so both give the same numbers. Each sub-env's feedforward is computed once per episode
    from its reference, and with it, for a ``tare``, the sensor's zero from readings of its plant
    at rest (``rest_readings``), sub-env ``i``'s noise from a generator seeded ``(seed + i,
    TARE_STREAM)`` by :meth:`seed`, as the wrapped scalar env's."""

    def __init__(self, venv: VecEnv, residual_scale: float, zero: str = "tare") -> None:
        super().__init__(venv, observation_space=residual_observation_space(venv.observation_space))
        self._vector = episode_source(venv)
        self._rows = ResidualRows(residual_scale, venv.num_envs, self._vector.dt)
        self.scale = self._rows.scale
        self.zero = check_sensor_zero(zero)
        self._rngs = [np.random.default_rng() for _ in range(venv.num_envs)]

    def seed(self, seed: int | None = None):
        if seed is not None:
            self._rngs = [np.random.default_rng((seed + i, TARE_STREAM)) for i in range(self.num_envs)]
        return self.venv.seed(seed)

    def _begin(self, rows: np.ndarray) -> None:
        """New episodes of sub-envs ``rows``: their feedforward, from the start, and sensor zero."""
        tasks, dt, params = self._vector.tasks, self._vector.dt, self._vector.template.public_params
        zeros = None
        if self.zero == "tare":
            n = tare_periods(dt)
            zeros = [float(np.mean(self.venv.rest_readings(np.array([i]), n, self._rngs[i]))) for i in rows]
        self._rows.begin(rows, [feedforward_actions(tasks[i], dt, params) for i in rows], zeros)

    def reset(self) -> np.ndarray:
        obs = self.venv.reset()
        rows = np.arange(self.num_envs)
        self._begin(rows)
        return self._rows.observe(obs, rows)

    def step_async(self, actions: np.ndarray) -> None:
        self.venv.step_async(self._rows.act(actions).reshape(self.num_envs, 1))

    def step_wait(self):
        obs, rewards, dones, infos = self.venv.step_wait()
        done = np.flatnonzero(dones)
        if done.size:  # the last observation with the ending episode's feedforward, then the next episode's
            last = self._rows.observe(np.stack([infos[i]["terminal_observation"] for i in done]), done)
            for j, i in enumerate(done):
                infos[i]["terminal_observation"] = last[j]
            self._begin(done)
        return self._rows.observe(obs, np.arange(self.num_envs)), rewards, dones, infos


class ProfileMix(BatchedVecEnv):
    """Training envs on several plant profiles at once: one :class:`SB3VecEnv` per profile, their
    sub-envs side by side (the first ``sizes[0]`` on the first profile, and so on), seen by SB3 as
    one ``VecEnv``. ``seed(s)`` gives sub-env ``i`` seed ``s + i`` whatever its profile, as one
    :class:`SB3VecEnv` would. For the twins' ensemble (``dea-gym train --plant twin,twin-offset,twin-creep``):
    what the paper cannot decide between, a policy should be trained on."""

    def __init__(self, num_envs: int, plants: Sequence[str], **kwargs: Any) -> None:
        if not plants or num_envs < len(plants):
            raise ValueError(
                f"a profile mix needs at least one plant and one env per plant; got {plants!r}, {num_envs}"
            )
        sizes = [num_envs // len(plants) + (k < num_envs % len(plants)) for k in range(len(plants))]
        self.parts = [SB3VecEnv(n, plant=plant, **kwargs) for n, plant in zip(sizes, plants, strict=True)]
        self._starts = np.cumsum([0, *sizes])
        first = self.parts[0]
        self.template, self.dt = first.venv.template, first.venv.dt  # before VecEnv's init reads render_mode
        super().__init__(num_envs, first.observation_space, first.action_space)

    @property
    def tasks(self) -> list[Any]:
        """The reference of each sub-env's episode, in order."""
        return [task for part in self.parts for task in part.venv.tasks]

    def seed(self, seed: int | None = None) -> list[int | None]:
        return [
            s
            for k, part in enumerate(self.parts)
            for s in part.seed(None if seed is None else seed + int(self._starts[k]))
        ]

    def reset(self) -> np.ndarray:
        return np.concatenate([part.reset() for part in self.parts])

    def rest_readings(self, rows: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
        """:meth:`dea_gym.envs.sb3.SB3VecEnv.rest_readings` of the sub-envs ``rows``, each in its profile's env."""
        rows = np.asarray(rows)
        parts = np.searchsorted(self._starts, rows, side="right") - 1
        out = np.empty((n, len(rows)))
        for k in np.unique(parts):
            mine = parts == k
            out[:, mine] = self.parts[k].rest_readings(rows[mine] - self._starts[k], n, rng)
        return out

    def step_async(self, actions: np.ndarray) -> None:
        for k, part in enumerate(self.parts):
            part.step_async(actions[self._starts[k] : self._starts[k + 1]])

    def step_wait(self):
        results = [part.step_wait() for part in self.parts]
        obs, rewards, dones = (np.concatenate([r[j] for r in results]) for j in range(3))
        return obs, rewards, dones, [info for r in results for info in r[3]]

    def close(self) -> None:
        for part in self.parts:
            part.close()


def episode_source(venv: VecEnv) -> Any:
    """What holds the episodes of a training env's sub-envs (their ``tasks``, the ``template`` env
    and ``dt``), under any wrappers: the :class:`~dea_gym.envs.vector.DEAActuatorVectorEnv` inside
    an :class:`SB3VecEnv`, or a :class:`ProfileMix`."""
    inner = venv.unwrapped
    return inner if isinstance(inner, ProfileMix) else inner.venv


class SensorOffset(VecEnvWrapper):
    """Training plants with a sensor zero error: each episode's readings (the observation's measured
    entries) are off by a constant drawn uniformly from ``[-limit, limit]`` m, as a sensor offset
    would make them. The twin's own offset is 0 and randomisation scales it, so without this no
    training episode has one, and a policy that drives the measured error to zero leaves the
    offset as its tracking error on a plant that has one (the `twin-offset` profile's 3.3 um).
    Training only. The draws come from a generator of their own, seeded by :meth:`seed`."""

    def __init__(self, venv: VecEnv, limit: float) -> None:
        super().__init__(venv)
        if not 0.0 < limit <= 1e-4:
            raise ValueError(f"sensor_offset must be in (0, 1e-4] m; got {limit!r}")
        self.limit = float(limit)
        self._rng = np.random.default_rng()
        self._offset = np.zeros(venv.num_envs)

    def seed(self, seed: int | None = None):
        self._rng = np.random.default_rng(None if seed is None else (seed, SENSOR_OFFSET_STREAM))
        return self.venv.seed(seed)

    def _draw(self, rows: np.ndarray) -> None:
        self._offset[rows] = self._rng.uniform(-self.limit, self.limit, size=len(rows)) / X_SCALE

    def rest_readings(self, rows: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
        """The readings of :meth:`dea_gym.envs.sb3.SB3VecEnv.rest_readings`, off by the episodes' offsets."""
        return self.venv.rest_readings(rows, n, rng) + self._offset[rows] * X_SCALE

    def _shifted(self, obs: np.ndarray, offset: np.ndarray) -> np.ndarray:
        obs = obs.copy()
        obs[..., MEASURED] += offset[..., None].astype(np.float32)
        return obs

    def reset(self) -> np.ndarray:
        obs = self.venv.reset()
        self._draw(np.arange(self.num_envs))
        return self._shifted(obs, self._offset)

    def step_wait(self):
        obs, rewards, dones, infos = self.venv.step_wait()
        done = np.flatnonzero(dones)
        for i in done:
            infos[i]["terminal_observation"] = self._shifted(infos[i]["terminal_observation"], self._offset[i])
        self._draw(done)
        return self._shifted(obs, self._offset), rewards, dones, infos


SENSOR_OFFSET_STREAM = 0x5E50
"""Second word of the seed of :class:`SensorOffset`'s generator, so its stream is not a sub-env's."""
MEASURED = [OBS_MEASURED, OBS_MEASURED_PREV]
"""The observation's measured entries."""


class FailureCost(VecEnvWrapper):
    """A training reward that charges breaking the membrane once more.

    Written when ``DEAActuator-v0`` ended an episode on a failure (breakdown, loss of tension)
    without a charge, so that a failure stopped the costs and off-policy learners broke the
    membrane early. It charges a terminated (not truncated) episode's last step the discounted cost
    of the env's largest per-step tracking cost for ever after, ``ERROR_COST_CAP / (1 - gamma)``.
    The env now charges a failure the worst step cost for every period left
    (:func:`dea_gym.envs.core.reward`), and this comes on top (docs/rl.md says what replacing the
    two by one discounted charge did). Training only: evaluation and the leaderboard use the env's
    own reward and metrics. rl-zoo3 applies it from the YAML
    key ``vec_env_wrapper`` (``- baselines.rl.envs.FailureCost: {gamma: 0.98}``), as ``dea-gym train`` does.
    """

    def __init__(self, venv: VecEnv, gamma: float) -> None:
        super().__init__(venv)
        if not 0.0 < gamma < 1.0:
            raise ValueError(f"FailureCost gamma must be in (0, 1); got {gamma!r}")
        self.cost = ERROR_COST_CAP / (1.0 - gamma)

    def reset(self) -> np.ndarray:
        return self.venv.reset()

    def step_wait(self):
        obs, rewards, dones, infos = self.venv.step_wait()
        for i in np.flatnonzero(dones):
            if not infos[i].get("TimeLimit.truncated", False):
                rewards[i] -= self.cost
        return obs, rewards, dones, infos


def make_training_env(
    hp: Hyperparams, env_kwargs: dict[str, Any], n_envs: int | None = None, plants: Sequence[str] = ()
) -> VecEnv:
    """``SB3VecEnv(n_envs or hp.n_envs, **env_kwargs)`` (a :class:`ProfileMix` of them for several
    ``plants``): with sensor offsets, residual, wrapped
    (``vec_env_wrapper``) and normalised as ``hp`` says (the last two in rl-zoo3's order)."""
    n = n_envs or hp.n_envs
    env: VecEnv = ProfileMix(n, plants, **env_kwargs) if len(plants) > 1 else SB3VecEnv(n, **env_kwargs)
    if hp.sensor_offset is not None:
        env = SensorOffset(env, hp.sensor_offset)
    if hp.residual_scale is not None:
        env = ResidualVecEnv(env, hp.residual_scale, hp.sensor_zero)
    for wrapper, kwargs in hp.vec_env_wrappers:
        env = wrapper(env, **kwargs)
    if hp.normalize is not None:
        env = VecNormalize(env, **hp.normalize)
    return env
