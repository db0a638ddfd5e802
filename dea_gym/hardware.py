"""The rig around the membrane: DAC, high-voltage amplifier and displacement sensor.

The paper's rig: an NI PCI-6014 board (16-bit analog output over a fixed +-10 V), a Trek 10/40A
amplifier (x1000, 0-10 kV) and a Micro-Epsilon ILD1700 laser sensor. The paper gives none of their
bandwidths or noise levels; the defaults here are ideal (every effect off), and the ``twin``
profile sets the calibrated values. Each effect switches off on its own: ``bandwidth=inf``,
``slew_rate=inf``, ``DAC`` absent, ``noise=0``, ``resolution=0``, ``latency=0``.

What each device does to a signal is a function marked ``@jitable`` (:func:`quantized`,
:func:`slewed`, :func:`reading`): the steps of :mod:`dea_gym.plant.period`, compiled or not, call the
first two, and :meth:`Sensor.read` calls :func:`reading`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from dea_gym.physics.jit import ENABLED, clip, isfinite, jitable, kernel, rint, select
from dea_gym.physics.params import check_range


@jitable
def quantized(volts, lsb):
    """The output level nearest to ``volts`` of a DAC whose step is ``lsb`` (halves to even)."""
    return rint(volts / lsb) * lsb


@jitable
def slewed(output, demand, step):
    """The demand moved at most ``step`` from the present ``output`` (``inf``: unlimited)."""
    return clip(demand, output - step, output + step)


@jitable
def reading(x, z, noise, resolution, offset):
    """A sensor's reading of the (already delayed) displacement ``x`` given a standard normal draw
    ``z``: ``x + offset + noise z``, rounded to ``resolution`` (0: not rounded). A displacement too
    large to count in steps of ``resolution`` (beyond float range) is read unrounded."""
    x = x + offset + noise * z
    if resolution > 0.0:
        steps = x / resolution
        x = select(isfinite(steps), rint(steps) * resolution, x)
    return x


_read_one = kernel(error_model="numpy")(reading) if ENABLED else reading
""":func:`reading` of one displacement, compiled when numba is installed (cheaper per call than in Python)."""


V_MAX = 10e3
"""Output limit of the paper's Trek 10/40A amplifier, V: the default amplifier's, and the top of the
env's action range (:func:`dea_gym.envs.dea_actuator.action_to_voltage`)."""


@dataclass(frozen=True)
class Amplifier:
    """High-voltage amplifier: output ``gain * input`` limited to ``[0, v_max]``, through a
    first-order lag of ``bandwidth`` Hz. The slew limit bounds how far the demanded output may move
    in one control period (``slew_rate * dt``); the lag is then integrated exactly, so a fast
    amplifier never makes the integration stiff."""

    gain: float = 1000.0
    """Voltage gain (Trek 10/40A: 1000 V/V)."""
    v_max: float = V_MAX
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


@dataclass(frozen=True)
class Sensor:
    """Displacement sensor: the true displacement ``latency`` samples ago, plus a constant zero
    error ``offset`` (m) and white Gaussian noise of standard deviation ``noise`` (m), rounded to
    ``resolution`` (m)."""

    noise: float = 0.0
    resolution: float = 0.0
    latency: int = 0
    offset: float = 0.0
    """Zero error, m: what the sensor reads with the mass at rest (a zeroing error or drift since
    zeroing; feedback on the reading tracks the reference shifted by it)."""

    def __post_init__(self) -> None:
        check_range("Sensor.noise", self.noise, high=1e-3, low_inclusive=True)
        check_range("Sensor.resolution", self.resolution, high=1e-3, low_inclusive=True)
        if not isinstance(self.latency, (int, np.integer)) or not 0 <= self.latency <= 100:
            raise ValueError(f"Sensor.latency must be an integer number of samples in [0, 100]; got {self.latency!r}")
        check_range("Sensor.offset", self.offset, low=-1e-3, high=1e-3, low_inclusive=True)


def sensor_reading(x, rng: np.random.Generator, noise, resolution: float, offset):
    """One :func:`reading` of the (already delayed) true displacement ``x`` (a float, or an array
    for a batch, ``noise`` and ``offset`` then one value per member), drawing the noise from
    ``rng`` (nothing is drawn when there is none)."""
    if type(x) is float and type(noise) is float:  # one plant: Python floats, cheaper
        return _read_one(x, rng.standard_normal() if noise > 0.0 else 0.0, noise, resolution, float(offset))
    z = 0.0
    if np.any(noise > 0.0):
        z = rng.standard_normal() if np.ndim(x) == 0 else rng.standard_normal(np.shape(x))
    with np.errstate(over="ignore"):
        x = reading(x, z, noise, resolution, offset)
    return x if np.ndim(x) else float(x)
