"""How many control periods the sensor's reading lags the plant: one short step experiment.

A voltage step to the paper model's static voltage of ``STEP_TARGET`` is applied open loop for
``STEP_DURATION`` s. The time at which the measured displacement first crosses half the target,
interpolated between samples, is compared with the same crossing for the paper's model (simulated
on the exact Eq. (1) plant); the difference, rounded to whole periods, is the latency. The first
rise of a step is steep (about 30 um/ms at the crossing), so a few um of noise or a 25 % error in
the mass move the crossing by well under half a period.
"""

from __future__ import annotations

import numpy as np

from dea_gym.evaluation import AgentContext
from dea_gym.physics import model
from dea_gym.plant import PlantConfig, run_open_loop

STEP_TARGET = 110e-6
"""Displacement whose static voltage (paper model) the step demands, m."""
STEP_DURATION = 0.05
"""Length of the step experiment, s (the first peak comes at ~8 ms)."""
MAX_LATENCY = 20
"""Largest latency reported, periods."""


def _crossing(x: np.ndarray, level: float) -> float:
    """Fractional sample index (reading ``k`` at ``k + 1``) at which ``x`` first reaches ``level``."""
    above = np.flatnonzero(x >= level)
    if len(above) == 0:
        return float(len(x))
    k = int(above[0])
    before = x[k - 1] if k > 0 else 0.0
    return k + (level - before) / (x[k] - before)


def estimate_latency(context: AgentContext) -> int:
    """The sensor's latency in control periods, from one step experiment on the plant (module doc)."""
    volts = np.full(round(STEP_DURATION / context.dt), float(model.static_voltage(STEP_TARGET, context.model)))
    measured = context.run_open_loop(volts).x
    simulated = run_open_loop(PlantConfig(membrane=context.model), volts, context.dt).x
    shift = _crossing(measured, 0.5 * STEP_TARGET) - _crossing(simulated, 0.5 * STEP_TARGET)
    return int(min(max(round(shift), 0), MAX_LATENCY))


def run_aligned(context: AgentContext, voltages: np.ndarray, latency: int) -> np.ndarray:
    """Run ``voltages`` open loop (the last held ``latency`` periods longer) and return the reading of
    the displacement at the end of each period of ``voltages``, the sensor's latency taken out."""
    volts = np.concatenate([voltages, np.full(latency, voltages[-1])])
    return context.run_open_loop(volts).x[latency:]
