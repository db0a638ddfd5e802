"""Reference trajectories x_d(t) (m) with their analytic derivatives.

Each trajectory is a small frozen dataclass: it knows its duration, its range and how to evaluate
its position, velocity and acceleration at an array of times (s). Beyond ``duration`` a trajectory
holds its last value. Velocities and accelerations are right-continuous and omit the impulses at
corners and jumps (the feedforward averages forces over a sample and handles corners itself).

The analytic trajectories (``stackable``) can also hold a column of values in every field:
:func:`stack` makes one from several of a kind, and its ``position`` at times of shape ``(m, n)``
evaluates all ``m`` at once, with the same numbers (the vector env fills its references so).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.interpolate import CubicSpline

from dea_gym.csvfile import read_columns
from dea_gym.physics.params import check_range, init_field_names

MAX_DISPLACEMENT = 1e-3
"""Largest reference displacement accepted, m: far beyond the paper's 110 um range, and about
what 0-10 kV can reach on the paper's membrane. Catches references given in um instead of m."""
MAX_DURATION = 3600.0
"""Longest reference accepted, s."""
MIN_SAMPLE_INTERVAL = 1e-6
"""Shortest time step between a user's samples, s (the env's shortest control period)."""


def _clip_time(t, duration: float) -> np.ndarray:
    return np.minimum(np.maximum(np.asarray(t, dtype=float), 0.0), duration)  # np.clip's numbers, cheaper


@dataclass(frozen=True)
class Trajectory:
    """Base class: a named reference of a given duration (s). Subclasses define ``_eval``."""

    duration: float

    name = "trajectory"
    stackable = False
    """Whether :func:`stack` takes this kind (its fields are numbers or tuples of numbers, and its
    formulas broadcast them)."""
    steplike = False
    """True for references made of jumps (stairs), which the paper's feedforward treats as
    voltage steps."""

    def __post_init__(self) -> None:
        check_range(f"{type(self).__name__}.duration", self.duration, high=MAX_DURATION)

    def _eval(self, t: np.ndarray, order: int) -> np.ndarray:
        raise NotImplementedError

    def position(self, t) -> np.ndarray:
        """Reference displacement x_d(t), m."""
        return self._eval(_clip_time(t, self.duration), 0)

    def velocity(self, t) -> np.ndarray:
        """dx_d/dt, m/s (zero before 0 and after ``duration``)."""
        t = np.asarray(t, dtype=float)
        return np.where((t >= 0.0) & (t < self.duration), self._eval(_clip_time(t, self.duration), 1), 0.0)

    def acceleration(self, t) -> np.ndarray:
        """d^2x_d/dt^2, m/s^2, without impulses (zero before 0 and after ``duration``)."""
        t = np.asarray(t, dtype=float)
        return np.where((t >= 0.0) & (t < self.duration), self._eval(_clip_time(t, self.duration), 2), 0.0)

    def value_range(self, dt: float = 1e-3) -> tuple[float, float]:
        """(min, max) of x_d over the duration, sampled every ``dt``."""
        x = self.position(np.arange(0.0, self.duration + dt / 2, dt))
        return float(x.min()), float(x.max())

    def steps(self, dt: float) -> int:
        """Number of control periods of length ``dt`` that the trajectory lasts."""
        return max(1, round(self.duration / dt))


def _check_displacement(owner: str, name: str, value) -> None:
    check_range(f"{owner}.{name}", value, low=-MAX_DISPLACEMENT, high=MAX_DISPLACEMENT, low_inclusive=True)


def _check_amplitude(owner: str, name: str, value) -> None:
    check_range(f"{owner}.{name}", value, high=MAX_DISPLACEMENT, low_inclusive=True)


def _check_phase(owner: str, name: str, value) -> None:
    check_range(f"{owner}.{name} (rad)", value, low=-math.inf, low_inclusive=True)  # any finite angle


@dataclass(frozen=True)
class Triangle(Trajectory):
    """Symmetric triangle wave from ``low`` up to ``high`` and back, every ``period`` s, starting at ``low``."""

    low: float = 0.0
    high: float = 110e-6
    period: float = 4.0
    name = "triangle"
    stackable = True

    def __post_init__(self) -> None:
        super().__post_init__()
        _check_displacement("Triangle", "low", self.low)
        _check_displacement("Triangle", "high", self.high)
        check_range("Triangle.period", self.period, high=MAX_DURATION)

    def _eval(self, t, order):
        phase = np.mod(t / self.period, 1.0)
        rising = phase < 0.5
        slope = 2.0 * (self.high - self.low) / self.period
        if order == 0:
            frac = np.where(rising, 2.0 * phase, 2.0 - 2.0 * phase)
            return self.low + (self.high - self.low) * frac
        if order == 1:
            return np.where(rising, slope, -slope)
        return np.zeros_like(t)


@dataclass(frozen=True)
class Sinusoid(Trajectory):
    """``mean - amplitude cos(2 pi f t + phase)``: with phase 0 it starts at rest at its lowest point."""

    mean: float = 55e-6
    amplitude: float = 55e-6
    frequency: float = 0.5
    phase: float = 0.0
    name = "sinusoid"
    stackable = True

    def __post_init__(self) -> None:
        super().__post_init__()
        _check_displacement("Sinusoid", "mean", self.mean)
        _check_amplitude("Sinusoid", "amplitude", self.amplitude)
        check_range("Sinusoid.frequency", self.frequency, high=1000.0)
        _check_phase("Sinusoid", "phase", self.phase)

    def _eval(self, t, order):
        w = 2.0 * math.pi * self.frequency
        arg = w * t + self.phase
        if order == 0:
            return self.mean - self.amplitude * np.cos(arg)
        if order == 1:
            return self.amplitude * w * np.sin(arg)
        return self.amplitude * w * w * np.cos(arg)


@dataclass(frozen=True)
class Stair(Trajectory):
    """Piecewise-constant levels (m), each held for ``hold`` s; the duration is ``len(levels) * hold``."""

    duration: float = field(init=False)
    levels: tuple[float, ...] = (30e-6, 90e-6, 110e-6, 90e-6, 30e-6)
    hold: float = 1.0
    name = "stair"
    stackable = True
    steplike = True

    def __post_init__(self) -> None:
        try:
            object.__setattr__(self, "levels", tuple(v if isinstance(v, np.ndarray) else float(v) for v in self.levels))
        except (TypeError, ValueError):
            raise ValueError(f"Stair.levels must be a sequence of displacements (m); got {self.levels!r:.80}") from None
        if not self.levels:
            raise ValueError("Stair.levels must hold at least one level")
        check_range("Stair.hold", self.hold, high=MAX_DURATION)
        object.__setattr__(self, "duration", self.hold * len(self.levels))
        super().__post_init__()
        for i, level in enumerate(self.levels):
            _check_displacement("Stair", f"levels[{i}]", level)

    def stair_index(self, t) -> np.ndarray:
        """Index of the stair in force at time ``t``."""
        return np.clip(np.floor(np.asarray(t) / self.hold + 1e-9).astype(int), 0, len(self.levels) - 1)

    def _eval(self, t, order):
        if order != 0:
            return np.zeros_like(t)
        index = self.stair_index(t)
        if not isinstance(self.levels[0], np.ndarray):
            return np.asarray(self.levels)[index]
        x = np.zeros(np.broadcast_shapes(index.shape, self.levels[0].shape))  # a stack: one level per row
        for i, level in enumerate(self.levels):
            x = np.where(index == i, level, x)
        return x


@dataclass(frozen=True)
class Multisine(Trajectory):
    """``mean + sum_k a_k sin(2 pi f_k t + p_k)``: stays within ``mean +- sum_k a_k``."""

    mean: float = 55e-6
    amplitudes: tuple[float, ...] = (20e-6,)
    frequencies: tuple[float, ...] = (1.0,)
    phases: tuple[float, ...] = (0.0,)
    name = "multisine"
    stackable = True

    def __post_init__(self) -> None:
        super().__post_init__()
        _check_displacement("Multisine", "mean", self.mean)
        if not len(self.amplitudes) == len(self.frequencies) == len(self.phases):
            raise ValueError("Multisine.amplitudes, frequencies and phases must have the same length")
        for f in self.frequencies:
            check_range("Multisine.frequencies", f, high=1000.0)
        for a in self.amplitudes:
            _check_amplitude("Multisine", "amplitudes", a)
        _check_amplitude("Multisine", "amplitudes (their sum)", sum(self.amplitudes, 0.0))
        for p in self.phases:
            _check_phase("Multisine", "phases", p)

    def _eval(self, t, order):
        out = np.full_like(t, self.mean) if order == 0 else np.zeros_like(t)
        for a, f, p in zip(self.amplitudes, self.frequencies, self.phases, strict=True):
            w = 2.0 * math.pi * f
            if order == 0:
                out = out + a * np.sin(w * t + p)
            elif order == 1:
                out = out + a * w * np.cos(w * t + p)
            else:
                out = out - a * w * w * np.sin(w * t + p)
        return out


@dataclass(frozen=True)
class Chirp(Trajectory):
    """``mean - amplitude cos(phi(t))`` with frequency rising linearly from ``f0`` to ``f1`` Hz."""

    mean: float = 55e-6
    amplitude: float = 30e-6
    f0: float = 0.2
    f1: float = 10.0
    name = "chirp"
    stackable = True

    def __post_init__(self) -> None:
        super().__post_init__()
        _check_displacement("Chirp", "mean", self.mean)
        _check_amplitude("Chirp", "amplitude", self.amplitude)
        check_range("Chirp.f0", self.f0, high=1000.0)
        check_range("Chirp.f1", self.f1, high=1000.0)

    def _eval(self, t, order):
        rate = (self.f1 - self.f0) / self.duration
        phi = 2.0 * math.pi * (self.f0 * t + 0.5 * rate * t * t)
        w = 2.0 * math.pi * (self.f0 + rate * t)
        if order == 0:
            return self.mean - self.amplitude * np.cos(phi)
        if order == 1:
            return self.amplitude * w * np.sin(phi)
        return self.amplitude * (w * w * np.cos(phi) + 2.0 * math.pi * rate * np.sin(phi))


@dataclass(frozen=True, eq=False)
class Sampled(Trajectory):
    """A user's trajectory given as samples ``times`` (s, from 0, increasing by at least
    ``MIN_SAMPLE_INTERVAL``, not necessarily uniformly, up to ``MAX_DURATION``) and ``positions``
    (m, within ``+-MAX_DISPLACEMENT``), interpolated by a cubic spline (derivatives from the spline)."""

    duration: float = field(init=False)
    times: np.ndarray = field(default_factory=lambda: np.array([0.0, 1.0]))
    positions: np.ndarray = field(default_factory=lambda: np.zeros(2))
    name = "sampled"

    def __post_init__(self) -> None:
        t = np.asarray(self.times, dtype=float)
        x = np.asarray(self.positions, dtype=float)
        if t.ndim != 1 or x.shape != t.shape or t.size < 2:
            raise ValueError(
                f"Sampled.times and positions must be 1-D arrays of one length >= 2; got shapes {t.shape} and {x.shape}"
            )
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(x))):
            raise ValueError("Sampled.times and positions must be finite (found NaN or inf)")
        too_close = np.diff(t) < MIN_SAMPLE_INTERVAL * (1.0 - 1e-6)  # 1 ppm: times computed as k * 1e-6 pass
        if np.any(too_close):
            i = int(np.argmax(too_close))
            raise ValueError(
                f"Sampled.times must be strictly increasing, by at least {MIN_SAMPLE_INTERVAL:g} s per sample; "
                f"got {t[i]!r} then {t[i + 1]!r} at samples {i} and {i + 1}"
            )
        if abs(t[0]) > 1e-12:
            raise ValueError(f"Sampled.times must start at 0 s; got {t[0]!r}")
        check_range("Sampled.times (s), the last", t[-1], high=MAX_DURATION)
        check_range("Sampled.positions (m)", x, low=-MAX_DISPLACEMENT, high=MAX_DISPLACEMENT, low_inclusive=True)
        object.__setattr__(self, "times", t)
        object.__setattr__(self, "positions", x)
        object.__setattr__(self, "duration", float(t[-1]))
        object.__setattr__(self, "_spline", CubicSpline(t, x, bc_type="clamped"))

    def _eval(self, t, order):
        return self._spline(t, order)


def stack_key(trajectory: Trajectory) -> tuple | None:
    """Which trajectories :func:`stack` can put together with this one (same kind, same number of
    levels or components), or ``None`` if it takes none (a user's samples or own kind)."""
    if not type(trajectory).stackable:
        return None
    return (type(trajectory), *(len(v) for v in _init_values(trajectory) if isinstance(v, tuple)))


def stack(trajectories: Sequence[Trajectory]) -> Trajectory:
    """One trajectory of the kind of ``trajectories`` (which share a :func:`stack_key`) whose fields
    hold theirs in a column, shape ``(m, 1)``; its ``position`` at times of shape ``(m, n)`` gives
    row ``i`` as ``trajectories[i].position`` would."""
    keys = {stack_key(t) for t in trajectories}
    if len(keys) != 1 or None in keys:
        raise ValueError(f"stack takes trajectories of one stackable kind and shape; got keys {keys}")
    first = trajectories[0]
    values = [_init_values(t) for t in trajectories]

    def column(j: int, k: int | None = None) -> np.ndarray:
        return np.array([v[j] if k is None else v[j][k] for v in values], dtype=float)[:, None]

    fields_ = {}
    for j, (name, value) in enumerate(zip(init_field_names(type(first)), values[0], strict=True)):
        fields_[name] = tuple(column(j, k) for k in range(len(value))) if isinstance(value, tuple) else column(j)
    return type(first)(**fields_)


def _init_values(trajectory: Trajectory) -> list:
    return [getattr(trajectory, name) for name in init_field_names(type(trajectory))]


def load_trajectory(path: str | Path) -> Sampled:
    """A user's reference from a CSV with a header naming the columns ``time`` (s) and
    ``displacement`` (m), in any order (other columns are ignored): a :class:`Sampled` trajectory,
    so the same checks apply (times from 0, increasing, not necessarily uniform; displacements
    within ``+-MAX_DISPLACEMENT``, which catches a file in µm). Errors name the file."""
    columns = read_columns(path, ("time", "displacement"), "SI units: s, m")
    try:
        return Sampled(times=columns["time"], positions=columns["displacement"])
    except ValueError as e:
        raise ValueError(f"{path}: {e}") from None
