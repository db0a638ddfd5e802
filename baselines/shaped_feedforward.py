"""The paper's feedforward with a stair's jumps replaced by smooth minimum-time transitions.

The paper feeds a stair to Eq. (2) as voltage steps (jumps ignored), which rings at 63 Hz with
damping ratio 0.05 for ~0.2 s after every jump. Here each jump becomes a minimum-jerk transition
``s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5`` (zero velocity and acceleration at both ends), centred
on the jump (the whole reference is known in advance, so it starts half a transition early and the
error is split before and after the jump); the first level, reached from rest at t = 0, starts at
t = 0. Each transition's duration is the shortest (on a 0.25 ms grid, not below
``min_transition``) for which Eq. (2) with the paper's model needs a voltage inside
``[0, voltage_margin * v_max]`` all along it: a minimum-time transition within the amplifier's
range. Eq. (2) of the smoothed stair (:func:`baselines.feedforward.feedforward_voltages`,
unchanged) then brings the mass to each level without exciting the resonance, as far as the model
is right.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field

import numpy as np

from baselines.feedforward import Feedforward, feedforward_voltages
from dea_gym.agents import AgentContext
from dea_gym.physics import model
from dea_gym.physics.params import MembraneParams
from dea_gym.tasks import Stair, Trajectory

STEP_GRID = 0.25e-3
"""Resolution of the transition durations searched, s."""
LONGEST_TRANSITION = 0.1
"""Longest transition searched, s (a 0-110 um jump needs about 4 ms)."""


def smooth_step(tau: np.ndarray, order: int) -> np.ndarray:
    """The minimum-jerk step ``s(tau)`` on ``[0, 1]`` (0 before, 1 after) or its derivative of ``order``."""
    inside = (tau > 0.0) & (tau < 1.0)
    u = np.clip(tau, 0.0, 1.0)
    if order == 0:
        return u * u * u * (10.0 - 15.0 * u + 6.0 * u * u)
    if order == 1:
        return np.where(inside, 30.0 * u * u * (1.0 - u) ** 2, 0.0)
    return np.where(inside, 60.0 * u * (1.0 - u) * (1.0 - 2.0 * u), 0.0)


@dataclass(frozen=True)
class SmoothStair(Trajectory):
    """``stair`` with the jump into level ``i`` spread over ``widths[i]`` s (see the module doc)."""

    duration: float = field(init=False)
    stair: Stair = field(default_factory=Stair)
    widths: tuple[float, ...] = ()
    name = "smooth-stair"

    def __post_init__(self) -> None:
        if len(self.widths) != len(self.stair.levels):
            raise ValueError(
                f"SmoothStair.widths must have one width per level ({len(self.stair.levels)}); got {len(self.widths)}"
            )
        for i, w in enumerate(self.widths):
            if not 0.0 < w <= self.stair.hold:
                raise ValueError(f"SmoothStair.widths[{i}] must lie in (0, {self.stair.hold}] s; got {w!r}")
        object.__setattr__(self, "duration", self.stair.duration)

    def transitions(self) -> list[tuple[float, float, float]]:
        """``(start s, width s, jump m)`` of each transition, from rest at 0 into the first level."""
        levels = np.asarray(self.stair.levels)
        jumps = np.diff(levels, prepend=0.0)
        starts = [0.0] + [i * self.stair.hold - 0.5 * w for i, w in enumerate(self.widths) if i > 0]
        return list(zip(starts, self.widths, jumps, strict=True))

    def _eval(self, t, order):
        out = np.zeros_like(t)
        for start, width, jump in self.transitions():
            out = out + jump * smooth_step((t - start) / width, order) / width**order
        return out


def shortest_transition(x_from: float, x_to: float, p: MembraneParams, v_max: float, floor: float) -> float:
    """The shortest minimum-jerk transition (s, on the ``STEP_GRID``, at least ``floor``) from rest at
    ``x_from`` to rest at ``x_to`` whose Eq. (2) voltage stays in ``[0, v_max]``."""
    widths = np.arange(max(floor, STEP_GRID), LONGEST_TRANSITION + STEP_GRID / 2, STEP_GRID)[:, None]
    tau = np.linspace(0.0, 1.0, 201)[None, 1:-1]
    jump = x_to - x_from
    lam = model.stretch(x_from + jump * smooth_step(tau, 0), p)
    phi_sq = model.inverse_voltage_squared(
        lam, jump * smooth_step(tau, 1) / widths / p.L1, jump * smooth_step(tau, 2) / widths**2 / p.L1, p
    )
    ok = np.all((phi_sq >= 0.0) & (phi_sq <= v_max * v_max), axis=1)
    return float(widths[np.argmax(ok), 0]) if ok.any() else LONGEST_TRANSITION


def smoothed_reference(task: Trajectory, context: AgentContext, floor: float, margin: float) -> Trajectory:
    """``task`` itself unless it is a :class:`Stair`; a stair with minimum-time transitions otherwise."""
    if not isinstance(task, Stair):
        return task
    levels = (0.0, *task.levels)
    widths = tuple(
        min(shortest_transition(a, b, context.model, margin * context.v_max, floor), task.hold)
        for a, b in itertools.pairwise(levels)
    )
    return SmoothStair(stair=task, widths=widths)


class ShapedFeedforward(Feedforward):
    """Eq. (2) feedforward of the stair with minimum-time smooth transitions (module doc); on every
    other task exactly the paper's ``feedforward``.

    Uses: the reference and the paper's identified parameters (``context.model``) for Eq. (2) and
    for the voltage-limited transition times. No measurements, no experiments, no trials.
    ``stats["transition_ms"]`` is the mean transition duration.
    """

    name = "feedforward-shaped"
    summary = "feedforward whose stair jumps become minimum-jerk moves as short as 0–10 kV allows"
    feedback = False
    min_transition = 5e-3
    """Shortest transition allowed, s: a third of the natural period, so the amplifier's lag and the
    model's error excite the 63 Hz mode little."""
    voltage_margin = 0.9
    """Fraction of ``v_max`` a transition may ask for."""

    def reset(self, task: Trajectory, context: AgentContext) -> None:
        self._context = context
        self.reference = smoothed_reference(task, context, self.min_transition, self.voltage_margin)
        self._voltages, clipped = feedforward_voltages(
            self.reference, context.dt, task.steps(context.dt), context.model
        )
        self.stats = {"clipped": clipped}
        if isinstance(self.reference, SmoothStair):
            self.stats["transition_ms"] = 1e3 * float(np.mean(self.reference.widths))
        self._k = 0
