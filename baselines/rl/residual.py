"""The residual agent's action: the paper's feedforward plus a scaled policy correction.

:class:`ResidualRows` holds the feedforward actions of a batch of episodes (one row each, computed
once per episode with :func:`baselines.feedforward.feedforward_voltages`), shows the policy the
env's observation, the feedforward it corrects, the slow part of the measured error, the sensor's
zero (:data:`SENSOR_ZEROS`), the reference's recent history and the readings' noise level
(:data:`FEATURES`), and turns policy actions into env actions, ``clip(a_ff[k] + scale *
a_policy, -1, 1)``. It is the one
implementation of that arithmetic: :class:`FeedforwardResidual` is its single-episode view, used by
:class:`ResidualWrapper` and by :class:`baselines.rl.agent.SB3Agent` in evaluation, and
:class:`baselines.rl.envs.ResidualVecEnv` uses it for every sub-env of the batched training env at
once.
"""

from __future__ import annotations

import hashlib
import inspect
from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from baselines.feedforward import feedforward_voltages
from baselines.latency import TARE, tare_periods
from dea_gym.agents.base import AgentContext
from dea_gym.envs.core import ERROR_SCALE, X_CENTER, X_SCALE
from dea_gym.envs.dea_actuator import N_OBS, OBS_MEASURED, OBS_MEASURED_PREV, OBS_REFERENCE, voltage_to_action
from dea_gym.physics.jit import ENABLED, clip, numba
from dea_gym.physics.params import MembraneParams
from dea_gym.tasks import Trajectory
from dea_gym.tasks.paper import UM

FEATURES = (
    "the env's observation: measured displacement now and a period earlier, reference now and"
    " 1, 2, 5, 10, 20, 50 ms ahead, previous action",
    "feedforward action of the coming period",
    "feedforward action 1, 5 and 20 periods ahead minus now, x10",
    "measured tracking error, low-passed over 0.1 s and over 1 s, in 10 um",
    "the sensor's zero (its reading of the membrane at rest, x = 0; SENSOR_ZEROS says how it is taken), in 10 um",
    "reference now minus its low-pass over 0.05, 0.5 and 5 s (the env's scaling), x5",
    "the readings' noise: the rms of their second difference over 0.1 s, / sqrt(6), in um",
)
"""What a residual policy sees. The measurement serves fast feedback (damping the ringing the
feedforward leaves), the low-passed errors the drift it misses through the twin's sensor noise
(2.4 um rms); without the raw measurement the policy validated at 3.2 um, with it 1.8 um (2.4 M
steps of residual-ppo, seed 0; the feedforward 6.3 um). The reference's history stands for the
hidden viscoelastic state: a Maxwell branch's strain is the stretch minus its low-pass over the
branch's time constant (the twin's are 0.04, 0.5 and 32 s), and the stretch follows the
reference; the filters start where a relaxed membrane at rest is (x = 0). With the sensor's zero
a policy trained on sensor offsets (:class:`baselines.rl.envs.SensorOffset`) can tell a zero error
from a tracking error. The noise level tells the twins apart (2.4 um rms on ``twin``, 0.15 um on
``twin-offset``), and with it how far the readings can be trusted: a second difference of the
readings is the sensor's noise times sqrt(6) plus the membrane's acceleration times dt^2: about
1e-3 um in a 5 Hz full-range sine, more in a ringing near its resonance, which the estimate then
counts as noise."""
SENSOR_ZEROS = ("tare", "first-reading")
"""How a residual policy's sensor zero is taken (the ``sensor_zero`` key of its YAML, recorded in
its manifest entry): ``tare``, the mean reading over :data:`baselines.latency.TARE` s at 0 V before
the episode, an open-loop experiment on the plant (:func:`sensor_zero`; the training env reads its
plants the same way, :meth:`dea_gym.plant.Plant.readings_at_rest`): the zero error to 0.17 um
under the twin's 2.4 um rms of noise; ``first-reading``, the episode's first reading, one sample
of that noise, which the models trained before the tare read."""
FF_PREVIEW = (1, 5, 20)
"""Periods ahead at which the feedforward's change is shown."""
FF_PREVIEW_GAIN = 10.0
"""Scale of the feedforward's changes (a 5 Hz full-range sine changes the action by ~0.03 per period)."""
ERROR_LOWPASS = (0.1, 1.0)
"""Time constants of the error's low-passes, s."""
REFERENCE_HISTORY = (0.05, 0.5, 5.0)
"""Time constants of the reference's low-passes, s."""
REFERENCE_HISTORY_GAIN = 5.0
"""Scale of the reference minus its low-passes (a full-range step is 2 before it)."""
NOISE_LOWPASS = 0.1
"""Time constant of the mean square of the readings' second difference, s (a running mean over
the episode's first such samples, so the estimate is unbiased from the start)."""
FEATURE_LIMIT = 10.0
"""Bound of the extra features (an error of 100 um)."""
N_FEATURES = N_OBS + 1 + len(FF_PREVIEW) + len(ERROR_LOWPASS) + 1 + len(REFERENCE_HISTORY) + 1
"""Length of a residual policy's observation."""
AT_REST = -X_CENTER / X_SCALE
"""The scaled displacement of the membrane at rest (x = 0), where the reference's low-passes start."""


class ResidualRows:
    """The residual arithmetic of ``n`` episodes at once, one row each (a batched env's sub-envs,
    or one episode). Every method takes the rows it concerns; the others keep their state. The
    arithmetic runs row by row in :func:`_observe_rows` and :func:`_act_rows`, compiled by numba
    when it is installed (then a period of one episode costs a few microseconds, less than the
    policy's forward pass)."""

    def __init__(self, scale: float, n: int, dt: float) -> None:
        self.scale = check_residual_scale(scale)
        self._ff = np.zeros((n, 1))
        self._last = np.zeros(n, dtype=np.int64)
        self._k = np.zeros(n, dtype=np.int64)
        self._error_gain = np.array([dt / (tau + dt) for tau in ERROR_LOWPASS])
        self._history_gain = np.array([dt / (tau + dt) for tau in REFERENCE_HISTORY])
        self._error_lp = np.zeros((n, len(ERROR_LOWPASS)))
        self._reference_lp = np.full((n, len(REFERENCE_HISTORY)), AT_REST)
        self._zero = np.zeros(n)
        self._tared = np.zeros(n, dtype=np.bool_)
        self._noise_gain = dt / (NOISE_LOWPASS + dt)
        self._before = np.zeros(n)
        self._noise_lp = np.zeros(n)

    def begin(
        self, rows: Sequence[int] | np.ndarray, actions: Sequence[np.ndarray], zeros: Sequence[float] | None = None
    ) -> None:
        """New episodes of ``rows`` with the feedforward actions ``actions`` (one array per row),
        kept in one array padded with each row's last value, which is what a period past the end
        reads, and the sensor zeros ``zeros`` (m, one per row: a ``tare``), or, if ``None``, each
        episode's first reading (``first-reading``)."""
        rows = np.asarray(rows, dtype=np.int64)
        width = max([self._ff.shape[1], *(len(a) for a in actions)])
        if width > self._ff.shape[1]:
            pad = np.repeat(self._ff[:, -1:], width - self._ff.shape[1], axis=1)
            self._ff = np.concatenate([self._ff, pad], axis=1)
        for i, a in zip(rows, actions, strict=True):
            self._ff[i, : len(a)] = a
            self._ff[i, len(a) :] = a[-1]
        self._last[rows] = self._ff.shape[1] - 1
        self._k[rows] = 0
        self._error_lp[rows] = 0.0
        self._reference_lp[rows] = AT_REST
        self._noise_lp[rows] = 0.0
        self._tared[rows] = zeros is not None
        if zeros is not None:
            self._zero[rows] = np.asarray(zeros, dtype=float) / ERROR_SCALE

    def observe(self, obs: np.ndarray, rows: np.ndarray) -> np.ndarray:
        """The policy's inputs (:data:`FEATURES`, one row per row of ``rows``) from the env's
        observations ``obs`` of those rows; call once per period of each."""
        out = np.empty((len(rows), N_FEATURES), dtype=np.float32)
        _observe(
            np.asarray(obs, dtype=np.float32),
            np.asarray(rows, dtype=np.int64),
            self._ff,
            self._k,
            self._last,
            self._error_lp,
            self._reference_lp,
            self._zero,
            self._tared,
            self._before,
            self._noise_lp,
            self._error_gain,
            self._history_gain,
            self._noise_gain,
            out,
        )
        return out

    def act(self, policy_actions: np.ndarray) -> np.ndarray:
        """The env actions of every row for ``policy_actions`` (one per row); advances each to its next period."""
        out = np.empty(len(self._k), dtype=np.float32)
        actions = np.asarray(policy_actions, dtype=np.float64).reshape(len(self._k))
        _act(actions, self._ff, self._k, self._last, self.scale, out)
        return out


FF_AHEAD = np.array(FF_PREVIEW, dtype=np.int64)
""":data:`FF_PREVIEW` as the kernel reads it."""
ERROR_UNITS = X_SCALE / ERROR_SCALE
"""Observation units of displacement per unit of the error features."""
NOISE_UNITS = X_SCALE / UM / np.sqrt(6.0)
"""Observation units of displacement per um of the noise feature, over sqrt(6) (a second
difference of white noise of standard deviation s has standard deviation sqrt(6) s)."""


def _observe_rows(
    obs, rows, ff, k, last, error_lp, reference_lp, zero, tared, before, noise_lp, error_gain, history_gain,
    noise_gain, out,
) -> None:  # fmt: skip
    """:meth:`ResidualRows.observe` into ``out``: row ``j`` of ``obs`` is episode ``rows[j]``'s;
    an episode's first observation (period 0) sets its ``zero`` unless it is ``tared``; ``before``
    holds each episode's reading two periods before its last observation's."""
    n_obs = obs.shape[1]
    for j in range(rows.shape[0]):
        i = rows[j]
        reference = np.float64(obs[j, OBS_REFERENCE])
        error = (reference - np.float64(obs[j, OBS_MEASURED])) * ERROR_UNITS
        for c in range(n_obs):
            out[j, c] = obs[j, c]
        now = ff[i, min(k[i], last[i])]
        c = n_obs
        out[j, c] = clip(now, -FEATURE_LIMIT, FEATURE_LIMIT)
        for n in FF_AHEAD:
            c += 1
            change = FF_PREVIEW_GAIN * (ff[i, min(k[i] + n, last[i])] - now)
            out[j, c] = clip(change, -FEATURE_LIMIT, FEATURE_LIMIT)
        for m in range(error_gain.shape[0]):
            error_lp[i, m] += error_gain[m] * (error - error_lp[i, m])
            c += 1
            out[j, c] = clip(error_lp[i, m], -FEATURE_LIMIT, FEATURE_LIMIT)
        if k[i] == 0 and not tared[i]:
            zero[i] = (np.float64(obs[j, OBS_MEASURED]) - AT_REST) * ERROR_UNITS
        c += 1
        out[j, c] = clip(zero[i], -FEATURE_LIMIT, FEATURE_LIMIT)
        for m in range(history_gain.shape[0]):
            reference_lp[i, m] += history_gain[m] * (reference - reference_lp[i, m])
            c += 1
            history = REFERENCE_HISTORY_GAIN * (reference - reference_lp[i, m])
            out[j, c] = clip(history, -FEATURE_LIMIT, FEATURE_LIMIT)
        measured, previous = np.float64(obs[j, OBS_MEASURED]), np.float64(obs[j, OBS_MEASURED_PREV])
        if k[i] >= 2:  # three readings of the episode: its first second difference
            gain = max(noise_gain, 1.0 / (k[i] - 1))
            noise_lp[i] += gain * ((measured - 2.0 * previous + before[i]) ** 2 - noise_lp[i])
        before[i] = previous
        c += 1
        out[j, c] = clip(np.sqrt(noise_lp[i]) * NOISE_UNITS, -FEATURE_LIMIT, FEATURE_LIMIT)


def _act_rows(actions, ff, k, last, scale, out) -> None:
    """:meth:`ResidualRows.act` into ``out``: ``clip(a_ff[k] + scale * action, -1, 1)`` per row."""
    for i in range(k.shape[0]):
        a = ff[i, min(k[i], last[i])] + scale * actions[i]
        out[i] = clip(a, -1.0, 1.0)
        k[i] += 1


_observe = numba.njit(cache=False, error_model="numpy")(_observe_rows) if ENABLED else _observe_rows
_act = numba.njit(cache=False, error_model="numpy")(_act_rows) if ENABLED else _act_rows


def features_sha256(zero: str) -> str:
    """The sha256 of what a residual policy's observation is with the sensor zero ``zero`` (one of
    :data:`SENSOR_ZEROS`): :data:`FEATURES`, the constants and the source of :func:`_observe_rows`
    and, for a ``tare``, of the code that takes it in evaluation (:func:`sensor_zero`) and in
    training (:meth:`dea_gym.plant.Plant.readings_at_rest`,
    :meth:`baselines.rl.envs.ResidualVecEnv._begin`). A residual model's manifest records it; a
    model trained on other features is stale (:func:`baselines.rl.agent.shipped_model_problems`)."""
    from baselines.rl.envs import ResidualVecEnv
    from dea_gym.plant import Plant

    constants = (FEATURES, FF_PREVIEW, FF_PREVIEW_GAIN, ERROR_LOWPASS, REFERENCE_HISTORY, REFERENCE_HISTORY_GAIN)
    constants += (NOISE_LOWPASS, FEATURE_LIMIT, N_FEATURES, AT_REST, ERROR_UNITS, NOISE_UNITS)
    constants += (check_sensor_zero(zero),)
    if zero == "tare":
        tare = (sensor_zero, Plant.readings_at_rest, ResidualVecEnv._begin)
        constants += (TARE, *(inspect.getsource(f) for f in tare))
    text = repr(constants) + inspect.getsource(_observe_rows)
    return hashlib.sha256(text.encode()).hexdigest()


def check_residual_scale(scale: float) -> float:
    """``scale`` as a float if it is a valid correction range, in ``(0, 2]``; ``ValueError`` otherwise."""
    if not 0.0 < scale <= 2.0:
        raise ValueError(f"residual_scale must be in (0, 2]; got {scale!r}")
    return float(scale)


def sensor_zero_problem(zero: object, field: str = "sensor_zero") -> str | None:
    """What is wrong with ``zero`` as a sensor zero, in one sentence that names ``field`` (for
    example ``"<file>: sensor_zero"``) and the allowed values (:data:`SENSOR_ZEROS`); ``None`` if
    nothing is."""
    return None if zero in SENSOR_ZEROS else f"{field} must be one of {list(SENSOR_ZEROS)}; got {zero!r}"


def check_sensor_zero(zero: object, field: str = "sensor_zero") -> str:
    """``zero`` if it is one of :data:`SENSOR_ZEROS`; otherwise ``ValueError`` with
    :func:`sensor_zero_problem`."""
    if (problem := sensor_zero_problem(zero, field)) is not None:
        raise ValueError(problem)
    return str(zero)


def sensor_zero(context: AgentContext) -> float:
    """The sensor's zero (m) as a ``tare`` residual agent takes it before an episode: the mean
    reading over :data:`baselines.latency.TARE` s at 0 V, an open-loop experiment through
    ``context`` (the leaderboard counts its time)."""
    return float(np.mean(context.run_open_loop(np.zeros(tare_periods(context.dt))).x))


def feedforward_actions(task: Trajectory, dt: float, params: MembraneParams) -> np.ndarray:
    """The paper's feedforward (Eq. (2) with the public model ``params``) of ``task``, as env actions."""
    volts, _ = feedforward_voltages(task, dt, task.steps(dt), params)
    return voltage_to_action(volts)


class FeedforwardResidual:
    """:class:`ResidualRows` of one episode: reset with a task, observe and act one period at a time."""

    def __init__(self, scale: float) -> None:
        self.scale = check_residual_scale(scale)
        self._rows: ResidualRows | None = None
        self._row = np.zeros(1, dtype=np.int64)

    def reset(self, task: Trajectory, dt: float, params: MembraneParams, zero: float | None) -> None:
        """Compute the feedforward of ``task`` with the public model ``params`` (Eq. (2)); the
        sensor's ``zero`` (m) is a tare's, or ``None``: the episode's first reading."""
        self._rows = ResidualRows(self.scale, 1, dt)
        self._rows.begin(self._row, [feedforward_actions(task, dt, params)], None if zero is None else [zero])

    def observe(self, obs: np.ndarray) -> np.ndarray:
        """The policy's input (:data:`FEATURES`) from the env's observation ``obs``; call once per period."""
        return self._rows.observe(np.asarray(obs)[None, :], self._row)[0]

    def act(self, policy_action: np.ndarray) -> np.ndarray:
        """The env action for ``policy_action``; advances to the next period."""
        return self._rows.act(policy_action)


def residual_observation_space(space: spaces.Box) -> spaces.Box:
    """The space of :meth:`FeedforwardResidual.observe` for the env's observation ``space``."""
    bound = np.full(N_FEATURES - N_OBS, FEATURE_LIMIT)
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


TARE_STREAM = 0x7A2E
"""Second seed word of the generators of the training envs' tares (the first: the sub-env's seed)."""


class ResidualWrapper(gym.Wrapper):
    """``DEAActuator-v0`` seen by a residual policy: observation + feedforward action, action =
    correction. A ``tare`` reads the episode's plant at rest with noise from a generator of its
    own, seeded ``(seed, TARE_STREAM)`` by a reset's ``seed``."""

    def __init__(self, env: gym.Env, residual_scale: float, zero: str = "tare") -> None:
        super().__init__(env)
        self.residual = FeedforwardResidual(residual_scale)
        self.zero = check_sensor_zero(zero)
        self.observation_space = residual_observation_space(env.observation_space)
        self._rng = np.random.default_rng()

    def reset(self, **kwargs: Any):
        obs, info = self.env.reset(**kwargs)
        if kwargs.get("seed") is not None:
            self._rng = np.random.default_rng((kwargs["seed"], TARE_STREAM))
        base = self.env.unwrapped
        zero = np.mean(base.plant.readings_at_rest(tare_periods(base.dt), self._rng)) if self.zero == "tare" else None
        self.residual.reset(base.task, base.dt, base.public_params, zero)
        return self.residual.observe(obs), info

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(self.residual.act(action))
        return self.residual.observe(obs), reward, terminated, truncated, info
