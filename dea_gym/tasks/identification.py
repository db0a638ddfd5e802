"""The paper's identification signals, as voltage programs Phi(t) (V) for open-loop experiments.

- quasi-static ramps at 0.1 and 0.02 kV/s (Fig. 2(b): fit of mu),
- the chirp Phi = V0 (1 + sin phi(t)), 1 -> 100 Hz linearly in 10 s (Fig. 2(c): fit of M and c),
- a voltage step (Fig. 2(d): settling and rising times).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from dea_gym.physics.params import check_range


@dataclass(frozen=True)
class VoltageRamp:
    """Voltage rising at ``rate`` V/s from 0 to ``peak`` and back down to 0 (triangle in time)."""

    rate: float = 100.0
    peak: float = 4000.0

    def __post_init__(self) -> None:
        check_range("VoltageRamp.rate", self.rate, high=1e7)
        check_range("VoltageRamp.peak", self.peak, high=10e3)

    @property
    def duration(self) -> float:
        return 2.0 * self.peak / self.rate

    def __call__(self, t) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        return np.clip(self.peak - np.abs(self.rate * t - self.peak), 0.0, None)


@dataclass(frozen=True)
class VoltageChirp:
    """``offset (1 + sin phi(t))`` with frequency rising linearly from ``f0`` to ``f1`` Hz in ``duration`` s."""

    offset: float = 1000.0
    f0: float = 1.0
    f1: float = 100.0
    duration: float = 10.0

    def __post_init__(self) -> None:
        check_range("VoltageChirp.offset", self.offset, high=5e3)
        check_range("VoltageChirp.f0", self.f0, high=1e4)
        check_range("VoltageChirp.f1", self.f1, high=1e4)
        check_range("VoltageChirp.duration", self.duration, high=3600.0)

    def frequency(self, t) -> np.ndarray:
        """Instantaneous frequency at ``t``, Hz."""
        return self.f0 + (self.f1 - self.f0) * np.asarray(t, dtype=float) / self.duration

    def __call__(self, t) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        phi = 2.0 * math.pi * (self.f0 * t + 0.5 * (self.f1 - self.f0) / self.duration * t * t)
        return self.offset * (1.0 + np.sin(phi))


@dataclass(frozen=True)
class VoltageStep:
    """A step from 0 to ``level`` V at ``t_step`` s, held for ``duration`` s in all."""

    level: float = 3857.0
    t_step: float = 0.0
    duration: float = 1.0

    def __post_init__(self) -> None:
        check_range("VoltageStep.level", self.level, high=10e3)
        check_range("VoltageStep.t_step", self.t_step, high=self.duration, low_inclusive=True)

    def __call__(self, t) -> np.ndarray:
        return np.where(np.asarray(t, dtype=float) >= self.t_step, self.level, 0.0)
