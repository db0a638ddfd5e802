"""The rig around the membrane: DAC, high-voltage amplifier and displacement sensor.

The paper's rig: an NI PCI-6014 board (16-bit analog output over a fixed +-10 V), a Trek 10/40A
amplifier (x1000, 0-10 kV) and a Micro-Epsilon ILD1700 laser sensor. The paper gives none of their
bandwidths or noise levels; the defaults here are ideal (every effect off), and the ``twin``
profile sets the calibrated values. Each effect switches off on its own: ``bandwidth=inf``,
``slew_rate=inf``, ``DAC`` absent, ``noise=0``, ``resolution=0``, ``latency=0``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from dea_gym.physics.params import check_range


@dataclass(frozen=True)
class Amplifier:
    """High-voltage amplifier: output ``gain * input`` limited to ``[0, v_max]``, through a
    first-order lag of ``bandwidth`` Hz. The slew limit bounds how far the demanded output may move
    in one control period (``slew_rate * dt``); the lag is then integrated exactly, so a fast
    amplifier never makes the integration stiff."""

    gain: float = 1000.0
    """Voltage gain (Trek 10/40A: 1000 V/V)."""
    v_max: float = 10e3
    """Output limit, V (the output cannot go below 0 V)."""
    bandwidth: float = math.inf
    """-3 dB bandwidth of the first-order output stage, Hz (inf: instantaneous)."""
    slew_rate: float = math.inf
    """Largest change of the demanded output per second, V/s (inf: unlimited)."""

    def __post_init__(self) -> None:
        check_range("Amplifier.gain", self.gain, low=1e-3, high=1e6, low_inclusive=True)
        check_range("Amplifier.v_max", self.v_max, high=100e3)
        check_range("Amplifier.bandwidth", self.bandwidth, allow_inf=True)
        check_range("Amplifier.slew_rate", self.slew_rate, allow_inf=True)

    @property
    def dynamic(self) -> bool:
        """Whether the output lags the demand (finite bandwidth)."""
        return bool(np.any(np.isfinite(self.bandwidth)))

    def slew(self, output, demand, dt: float):
        """The demand after the slew limit, given the present output."""
        if self.slew_rate == math.inf:
            return demand
        step = self.slew_rate * dt
        if type(demand) is float and type(output) is float:  # one plant: np.clip's numbers, in floats
            return min(max(demand, output - step), output + step)
        return np.minimum(np.maximum(demand, output - step), output + step)

    def decay(self, elapsed):
        """The part of the initial gap to the demand left after ``elapsed`` s of the lag (the
        output itself is :func:`dea_gym.physics.integrator.lagged`)."""
        return np.exp(-2.0 * math.pi * self.bandwidth * elapsed)


@dataclass(frozen=True)
class DAC:
    """Analog output quantisation: ``bits`` over ``[-span, span]`` V (PCI-6014: 16 bits, +-10 V)."""

    bits: int = 16
    span: float = 10.0

    def __post_init__(self) -> None:
        if not isinstance(self.bits, (int, np.integer)) or not 1 <= self.bits <= 32:
            raise ValueError(f"DAC.bits must be an integer in [1, 32]; got {self.bits!r}")
        check_range("DAC.span", self.span, low=1e-3, high=1e3, low_inclusive=True)

    @cached_property
    def lsb(self) -> float:
        """One step of the output, V (16 bits over +-10 V: 305 uV)."""
        return 2.0 * self.span / 2**self.bits

    def quantize(self, volts):
        """The nearest output level to ``volts`` (V at the DAC)."""
        if type(volts) is float:  # the same rounding (half to even) without numpy's scalar overhead
            return round(volts / self.lsb) * self.lsb
        return np.round(np.asarray(volts) / self.lsb) * self.lsb


@dataclass(frozen=True)
class Sensor:
    """Displacement sensor: the true displacement ``latency`` samples ago, plus white Gaussian noise
    of standard deviation ``noise`` (m), rounded to ``resolution`` (m)."""

    noise: float = 0.0
    resolution: float = 0.0
    latency: int = 0

    def __post_init__(self) -> None:
        check_range("Sensor.noise", self.noise, high=1e-3, low_inclusive=True)
        check_range("Sensor.resolution", self.resolution, high=1e-3, low_inclusive=True)
        if not isinstance(self.latency, (int, np.integer)) or not 0 <= self.latency <= 100:
            raise ValueError(f"Sensor.latency must be an integer number of samples in [0, 100]; got {self.latency!r}")

    def read(self, x, rng: np.random.Generator):
        """One reading of the (already delayed) true displacement ``x``. A displacement too large
        to count in steps of ``resolution`` (beyond float range) is read unrounded."""
        if type(x) is float and type(self.noise) is float:  # one plant: the same numbers, in floats
            if self.noise > 0.0:
                x = x + self.noise * rng.standard_normal()
            if self.resolution > 0.0 and math.isfinite(steps := x / self.resolution):
                x = round(steps) * self.resolution
            return float(x)
        if np.any(self.noise > 0.0):
            x = x + self.noise * (rng.standard_normal() if np.ndim(x) == 0 else rng.standard_normal(np.shape(x)))
        if np.any(self.resolution > 0.0):
            with np.errstate(over="ignore"):
                steps = x / self.resolution
            x = np.where(np.isfinite(steps), np.round(steps) * self.resolution, x)
        return x if np.ndim(x) else float(x)
