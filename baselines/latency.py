"""How many control periods the sensor's reading lags the plant: a short, repeated step experiment.

A voltage step to the paper model's static voltage of ``STEP_TARGET`` is applied open loop from rest
``STEP_REPEATS`` times for ``STEP_DURATION`` s, and the readings are averaged (the sensor noise
falls by the square root of the repeats). The step's timing alone cannot give the latency: an
amplifier that lags the demand and a mass heavier than the model's delay the response too, and
they are the plant's own dynamics, which an agent must make up for, not realign away (on the twin,
the half-way crossing of the step comes 4 periods after the paper model's, for a 2-period sensor
latency). What tells them apart is the onset: a latency holds the reading at rest and then shifts
the whole response, while a lag on the voltage rounds the start of the force (the square of the
lagged voltage) and shifts the ringing that follows by other amounts.

So for each candidate latency ``d`` the model - Eq. (1) with the paper's geometry and permittivity,
free mass, damping and modulus, behind a first-order amplifier lag of free bandwidth - is fitted
(least squares on the log-parameters, within ``FIT_BOUNDS`` of the paper's values) to the averaged
reading taken ``d`` periods earlier; the latency is the candidate of least residual. Candidates run
from 0 to one period past the shift of the half-way crossing from the paper model's (a lag and a
heavier mass only delay the crossing; a lighter one advances it by well under a period).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from dea_gym.agents import AgentContext
from dea_gym.hardware import Amplifier
from dea_gym.physics import model
from dea_gym.physics.params import MembraneParams, replace_unchecked
from dea_gym.plant import Plant, PlantConfig, run_open_loop

STEP_TARGET = 300e-6
"""Displacement whose static voltage (paper model) the step demands, m (6.3 kV: the first peak,
near 0.6 mm, stays below 60 MV/m, far from breakdown)."""
STEP_DURATION = 0.03
"""Length of one step, s (the first peak comes at ~8 ms, the first trough at ~16 ms; later, creep
that the fitted model leaves out would weigh as much as the onset)."""
STEP_REPEATS = 8
"""Steps averaged."""
LATENCY_FAMILY = "sensor latency (whole periods)"
"""The model family of the latency the step experiment identifies, as agents declare it
(:class:`dea_gym.agents.Knowledge`): the simulator's own (its sensor delays by whole periods)."""
MAX_LATENCY = 20
"""Largest latency reported, periods."""
START_BANDWIDTH = 300.0
"""Amplifier bandwidth the fit starts from, Hz."""
FIT_BOUNDS = {"M": (0.5, 2.0), "c": (0.2, 5.0), "mu": (0.5, 2.0), "bandwidth": (0.1, 30.0)}
"""Range of each fitted value, as factors of the paper's (of ``START_BANDWIDTH`` for the bandwidth)."""


def _crossing(x: np.ndarray, level: float) -> float:
    """Fractional sample index (reading ``k`` at ``k + 1``) at which ``x`` first reaches ``level``."""
    above = np.flatnonzero(x >= level)
    if len(above) == 0:
        return float(len(x))
    k = int(above[0])
    before = x[k - 1] if k > 0 else 0.0
    return k + (level - before) / (x[k] - before)


@dataclass(frozen=True)
class StepFit:
    """What the step experiment tells: the sensor's latency and the amplifier's bandwidth."""

    latency: int
    """Periods the reading lags the displacement."""
    bandwidth: float
    """-3 dB bandwidth of the amplifier's first-order lag fitted with that latency, Hz (the upper
    bound of ``FIT_BOUNDS`` for an amplifier too fast to tell from the step)."""
    residual: float
    """Mean squared residual of the fit, m^2."""


DIFF_STEP = 1e-3
"""Relative step of the fit's finite-difference Jacobian (``least_squares``' ``diff_step``)."""


def fit_onset(context: AgentContext, volts: np.ndarray, reading: np.ndarray, latency: int) -> StepFit:
    """The lagged-amplifier model fitted to ``reading`` taken ``latency`` periods late (module doc)."""
    p = context.model
    start = np.log([p.M, p.c, p.mu, START_BANDWIDTH])
    factors = np.log(np.array(list(FIT_BOUNDS.values())))
    low, high = start + factors[:, 0], start + factors[:, 1]
    residual = StepResidual(p, volts[: len(volts) - latency], reading, latency, context.dt, low, high)
    fit = least_squares(residual, start, bounds=(low, high), diff_step=DIFF_STEP)
    return StepFit(latency, float(np.exp(fit.x[3])), float(np.mean(fit.fun**2)) * STEP_TARGET**2)


class StepResidual:
    """The residual of :func:`fit_onset` at log-parameters ``theta`` (mass, damping, modulus,
    bandwidth): the model's response to ``volts``, ``latency`` periods late, less ``reading``, in
    units of the step.

    At each new ``theta`` it also simulates the points ``least_squares`` asks for next, those of
    its finite-difference Jacobian (``theta`` with one entry moved by :data:`DIFF_STEP` of itself,
    away from a bound it would cross), as one batch of plants, and answers them from that batch.
    Each member of a batch is the plant of one point, so every answer is the one-point
    simulation's, bit for bit; a point it did not foresee (or a batch in which a plant failed) is
    simulated on its own."""

    def __init__(
        self, p: MembraneParams, volts: np.ndarray, reading: np.ndarray, latency: int, dt: float,
        low: np.ndarray, high: np.ndarray,
    ) -> None:  # fmt: skip
        self.p, self.volts, self.reading, self.latency, self.dt = p, volts, reading, latency, dt
        self.low, self.high = low, high
        self._answers: dict[bytes, np.ndarray] = {}
        self.batches = 0
        """Batches simulated (a point and its Jacobian's)."""

    def __call__(self, theta: np.ndarray) -> np.ndarray:
        answer = self._answers.get(np.asarray(theta, dtype=float).tobytes())
        if answer is not None:
            return answer.copy()  # the caller's to keep or change
        points = [np.array(theta, dtype=float), *self._jacobian_points(np.array(theta, dtype=float))]
        values = [np.exp(point) for point in points]  # one point at a time, as a one-point simulation takes them
        x = self._simulate(values)
        if x is None:
            return self._residual(run_open_loop(self._config(*values[0]), self.volts, self.dt).x)
        self._answers = {point.tobytes(): self._residual(x[:, i]) for i, point in enumerate(points)}
        self.batches += 1
        return self._answers[points[0].tobytes()].copy()

    def _jacobian_points(self, theta: np.ndarray) -> list[np.ndarray]:
        """``theta`` with each entry moved as ``least_squares``' 2-point Jacobian moves it (SciPy's
        ``_numdiff``: a relative step, its sign flipped where it would leave the bounds)."""
        sign = np.where(theta >= 0.0, 1.0, -1.0)
        h = DIFF_STEP * sign * np.abs(theta)
        h = np.where((theta + h) - theta == 0.0, np.finfo(float).eps ** 0.5 * sign * np.maximum(1.0, np.abs(theta)), h)
        h = np.where((theta + h < self.low) | (theta + h > self.high), -h, h)
        points = []
        for i in range(len(theta)):
            point = theta.copy()
            point[i] = theta[i] + h[i]
            points.append(point)
        return points

    def _config(self, mass, damping, mu, bandwidth) -> PlantConfig:
        membrane = replace_unchecked(self.p, M=mass, c=damping, mu=mu)  # within FIT_BOUNDS of the paper's: valid
        return PlantConfig(membrane=membrane, amplifier=Amplifier(bandwidth=bandwidth))

    def _simulate(self, values: list[np.ndarray]) -> np.ndarray | None:
        """The true displacement of each point's plant (a column each), from one batch, or ``None``
        if a plant failed or the batch does not run in one compiled loop."""
        mass, damping, mu, bandwidth = (np.array(v) for v in zip(*values, strict=True))
        membrane = replace_unchecked(self.p, M=mass, c=damping, mu=mu)
        config = PlantConfig(membrane=membrane, amplifier=replace_unchecked(Amplifier(), bandwidth=bandwidth))
        plant = Plant(config)
        if not plant.runs_compiled():
            return None
        x, _ = plant.run(np.broadcast_to(self.volts[:, None], (len(self.volts), len(values))), self.dt)
        return None if np.any(plant.failure_code) else x

    def _residual(self, x: np.ndarray) -> np.ndarray:
        return (np.concatenate([np.zeros(self.latency), x]) - self.reading) / STEP_TARGET


def identify_step(context: AgentContext) -> StepFit:
    """The sensor's latency and the amplifier's bandwidth, from the repeated step experiment (module doc)."""
    volts = np.full(round(STEP_DURATION / context.dt), float(model.static_voltage(STEP_TARGET, context.model)))
    reading = np.mean([tared(context, volts) for _ in range(STEP_REPEATS)], axis=0)
    simulated = run_open_loop(PlantConfig(membrane=context.model), volts, context.dt).x
    shift = _crossing(reading, 0.5 * STEP_TARGET) - _crossing(simulated, 0.5 * STEP_TARGET)
    crossing = min(max(round(shift), 0), MAX_LATENCY)
    candidates = range(min(crossing + 1, MAX_LATENCY, len(volts) - 1) + 1)
    return min((fit_onset(context, volts, reading, d) for d in candidates), key=lambda fit: fit.residual)


def estimate_latency(context: AgentContext) -> int:
    """The sensor's latency in control periods (:func:`identify_step`)."""
    return identify_step(context).latency


TARE = 0.2
"""Seconds at 0 V before each experiment, whose mean reading is the sensor's zero (the mass is at
rest there): a sensor that does not read 0 at rest would otherwise bias every fit. With the twin's
2.4 um of noise the zero is known to 0.17 um at 1 ms."""


def tare_periods(dt: float) -> int:
    """Control periods of ``dt`` s in the :data:`TARE`."""
    return round(TARE / dt)


def tared(context: AgentContext, voltages: np.ndarray) -> np.ndarray:
    """Run ``voltages`` open loop after :data:`TARE` s at 0 V and return the reading at the end of
    each of their periods less the reading at rest (the plant starts at rest, so the 0 V periods
    leave it where it was)."""
    zero = tare_periods(context.dt)
    reading = context.run_open_loop(np.concatenate([np.zeros(zero), voltages])).x
    return reading[zero:] - np.mean(reading[:zero])


def run_aligned(context: AgentContext, voltages: np.ndarray, latency: int) -> np.ndarray:
    """Run ``voltages`` open loop (the last held ``latency`` periods longer) and return the reading of
    the displacement at the end of each period of ``voltages``, tared (:func:`tared`), the sensor's
    latency taken out."""
    volts = np.concatenate([voltages, np.full(latency, voltages[-1])])
    return tared(context, volts)[latency:]
