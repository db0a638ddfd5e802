"""The transition of ``DEAActuator-v0`` after the plant's period, written once.

An episode carries an :class:`EpisodeRow`: the measured displacements now and one period earlier,
the sum of its squared tracking errors and its previous action. :func:`initial` is a new episode's
row, :func:`transition` the next period's, :func:`observation`, :func:`reward` and
:func:`terminated` what the agent is given. They are plain functions of numbers: the scalar env
(:class:`~dea_gym.envs.dea_actuator.DEAActuatorEnv`) calls them on one episode's floats, the vector
env (:mod:`dea_gym.envs.vector`) on each sub-env's row in its compiled kernel, or on index arrays of
sub-envs in Python. The shells supply only what is random or looked up: the plant's period
(:mod:`dea_gym.plant`), the sensor's reading with its noise, and the references.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from dea_gym.physics.jit import clip, jitable, select

X_CENTER = 55e-6
"""Displacement mapped to 0 in the observation, m (the middle of the paper's 110 um range)."""
X_SCALE = 55e-6
"""Displacement per unit of observation, m: the paper's range maps to [-1, 1]."""
OBS_LIMIT = 64.0
"""Bound of the displacement entries of the observation (3.5 mm); values beyond are clipped."""
ERROR_SCALE = 10e-6
"""Tracking error (m) that costs 1 per step in the reward."""
ERROR_COST_CAP = 100.0
"""Largest tracking cost per step (an error of 100 um), so a wild policy's returns stay bounded."""
EFFORT_WEIGHT = 0.01
"""Weight of the squared action change in the reward."""
WORST_STEP_COST = ERROR_COST_CAP + EFFORT_WEIGHT * 2.0**2
"""The most a period can cost without a failure: the capped tracking cost and the largest action
change (from -1 to 1). A failure costs it for the failed period and every period left."""
INITIAL_ACTION = -1.0
"""The previous action a new episode's first observation shows: 0 V, the plant at rest."""


class EpisodeRow(NamedTuple):
    """What an episode carries from one period to the next (floats for one episode, or arrays of
    one entry per sub-env)."""

    x_meas: float
    """Measured displacement now, m."""
    x_meas_prev: float
    """Measured displacement one period earlier, m."""
    squared_errors: float
    """Sum of the squared true tracking errors of the episode's periods, m^2."""
    action: float
    """The previous action, in [-1, 1]."""


@jitable
def initial(reading) -> EpisodeRow:
    """A new episode's row, for the sensor's first ``reading`` (m): both readings are it, no
    error yet, the previous action :data:`INITIAL_ACTION`."""
    return EpisodeRow(reading, reading, 0.0, INITIAL_ACTION)


@jitable
def transition(row: EpisodeRow, moved, reading, x, x_ref, action) -> EpisodeRow:
    """The row after a period in which the agent chose ``action``: where the plant ``moved`` (it
    had not failed before the period), the sensor's new ``reading`` shifts in and the true error
    ``x - x_ref`` (m) adds to the sum; a failed plant holds its readings and adds nothing."""
    return EpisodeRow(
        select(moved, reading, row.x_meas),
        select(moved, row.x_meas, row.x_meas_prev),
        row.squared_errors + select(moved, (x - x_ref) ** 2, 0.0),
        action,
    )


@jitable
def chosen(condition, a: EpisodeRow, b: EpisodeRow) -> EpisodeRow:
    """Row ``a`` where ``condition`` holds, else ``b`` (entry by entry, for arrays of sub-envs)."""
    return EpisodeRow(
        select(condition, a.x_meas, b.x_meas),
        select(condition, a.x_meas_prev, b.x_meas_prev),
        select(condition, a.squared_errors, b.squared_errors),
        select(condition, a.action, b.action),
    )


@jitable
def scaled(x):
    """Displacements (m, a float or an array) as the observation shows them:
    ``(x - X_CENTER) / X_SCALE``, clipped to ``+-OBS_LIMIT``."""
    return clip((x - X_CENTER) / X_SCALE, -OBS_LIMIT, OBS_LIMIT)


@jitable
def observation(row: EpisodeRow, scaled_refs: tuple) -> tuple:
    """The entries of the observation of ``row``, in the order of the ``OBS_*`` indices of
    :mod:`dea_gym.envs.dea_actuator`: the measured displacements now and one period earlier (as
    :func:`scaled`), the references (a tuple of one per ``REFERENCE_OFFSETS``, already
    :func:`scaled`) and the previous action."""
    return (scaled(row.x_meas), scaled(row.x_meas_prev)) + scaled_refs + (row.action,)


@jitable
def reward(x, x_ref, action, prev_action, failed, period, max_steps):
    """The reward of period ``period`` (1 for the first) of an episode of ``max_steps`` periods,
    for true displacement ``x`` and reference ``x_ref`` (m):
    ``-min((e / ERROR_SCALE)^2, ERROR_COST_CAP) - EFFORT_WEIGHT (a - a_prev)^2``, or, if the plant
    failed in this period (``failed``), ``-WORST_STEP_COST (max(max_steps - period, 0) + 1)``: the
    failed period and every period the episode had left cost the most a period can cost. So a
    failed episode returns no more than any episode that shares its earlier periods and does not fail."""
    periods_left = clip((max_steps - period) * 1.0, 0.0, max_steps * 1.0) + 1.0
    error = (x - x_ref) / ERROR_SCALE
    tracking = -clip(error * error, 0.0, ERROR_COST_CAP) - EFFORT_WEIGHT * (action - prev_action) ** 2
    return select(failed, -WORST_STEP_COST * periods_left, tracking)


@jitable
def terminated(failure_code):
    """Whether the episode ends: the plant failed (a nonzero :class:`~dea_gym.physics.model.FailureCode`)."""
    return failure_code > 0


@jitable
def episode_e_rms(squared_errors, periods):
    """The rms tracking error (um) of the periods so far, from the sum of their squared true errors
    (m^2): ``info["e_rms"]``, 0 before the first period (on floats or arrays of sub-envs)."""
    return select(periods > 0, np.sqrt(squared_errors / np.maximum(periods, 1)) / 1e-6, 0.0)
