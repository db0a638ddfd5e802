"""The paper's experiments, run on any plant (or batch of plants), and the numbers it reports.

Each experiment applies a voltage program open loop, through the plant's DAC, amplifier and sensor,
and reads the sensor, as the rig did. :func:`paper_numbers` turns the records into every number of
the paper's Figs. 2-5 (the table of ``DESIGN.md`` section 2), with the paper's own procedure:

- mu, by fitting the static curve of Eq. (1) to the quasi-static ramps at 0.1 and 0.02 kV/s;
- fn and the resonance amplitude, from the 1 -> 100 Hz chirp (peak of the empirical transfer
  function, and the peak displacement);
- the settling time (last entry into the +-2 % band around the final value) and the rising time
  (time to the first peak, as the paper's inset shows) of a voltage step to the 110 um voltage;
- the feedforward's e_rms on the six paper tasks, on the true and the measured displacement.

Batches (array-valued configuration fields) run through the same code, which is what makes the
twin's calibration affordable.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from dea_gym import sysid
from dea_gym.evaluation import Episode, tracking_metrics
from dea_gym.physics import PAPER, model
from dea_gym.plant import PlantConfig, Response, run_open_loop
from dea_gym.tasks import PAPER_TASKS, VoltageChirp, VoltageRamp, VoltageStep

RAMP_RATES = (100.0, 20.0)
"""The paper's quasi-static ramp rates, V/s (Fig. 2(b))."""
RAMP_PEAK = 4000.0
"""Peak of the quasi-static ramps, V (about the 110 um range)."""
RAMP_DT = 0.02
"""Sample period of the quasi-static ramps, s (the dynamics at 63 Hz are not excited)."""
RAMP_SUBSTEPS = 4
"""RK4 substeps per ramp sample (5 ms: stable for the 63 Hz mode, exact enough for a slow ramp)."""
STEP_LEVEL = float(model.static_voltage(110e-6, PAPER))
"""Voltage of the step experiment: the static voltage of 110 um in the paper's model (3857 V)."""
STEP_DURATION = 2.0
"""Length of the step record, s; the final value is the mean of its last 0.2 s."""
SETTLING_BAND = 0.02
"""Settling band, a fraction of the final value."""
DT = 1e-3
"""Control period of the dynamic experiments, s."""


def ramp_experiments(config: PlantConfig, seed: int = 0) -> list[tuple[np.ndarray, Response]]:
    """The two quasi-static ramps up to ``RAMP_PEAK`` and back: ``[(voltage program, response), ...]``."""
    out = []
    slow = replace(config, substeps=RAMP_SUBSTEPS)
    for i, rate in enumerate(RAMP_RATES):
        ramp = VoltageRamp(rate=rate, peak=RAMP_PEAK)
        t = np.arange(round(ramp.duration / RAMP_DT)) * RAMP_DT
        program = ramp(t + 0.5 * RAMP_DT)
        out.append((program, run_open_loop(slow, program, RAMP_DT, seed + i)))
    return out


def chirp_experiment(config: PlantConfig, seed: int = 0) -> tuple[np.ndarray, Response]:
    """The 1 -> 100 Hz chirp ``1 kV (1 + sin phi(t))`` over 10 s."""
    chirp = VoltageChirp()
    t = np.arange(round(chirp.duration / DT)) * DT
    program = chirp(t + 0.5 * DT)
    return program, run_open_loop(config, program, DT, seed)


def step_experiment(config: PlantConfig, seed: int = 0) -> tuple[np.ndarray, Response]:
    """A voltage step to ``STEP_LEVEL`` at t = 0, recorded for ``STEP_DURATION`` s."""
    step = VoltageStep(level=STEP_LEVEL, duration=STEP_DURATION)
    program = step(np.arange(round(STEP_DURATION / DT)) * DT)
    return program, run_open_loop(config, program, DT, seed)


def step_times(response: Response) -> tuple[np.ndarray, np.ndarray]:
    """(settling time s, rising time s) of a step response, on the measured displacement.

    Settling: the time after which the displacement stays within +-2 % of its final value (the
    mean over the last 0.2 s). Rising: the time of the first peak (first maximum of the overshoot).
    """
    t, x = response.t, response.x_meas
    final = x[t >= t[-1] - 0.2].mean(axis=0)
    outside = np.abs(x - final) > SETTLING_BAND * np.abs(final)
    last_out = len(t) - 1 - np.argmax(outside[::-1], axis=0)
    settling = t[np.minimum(last_out + 1, len(t) - 1)]
    # first peak: the first sample after which the (true, noise-free) displacement starts to fall
    falling = np.diff(response.x, axis=0) < 0
    rising = t[np.argmax(falling, axis=0)]
    return settling, rising


def feedforward_errors(config: PlantConfig, seed: int = 0) -> dict[str, dict[str, np.ndarray]]:
    """The paper's feedforward on each paper task: task -> metrics (``tracking_metrics``)."""
    from baselines.feedforward import feedforward_voltages

    out = {}
    for i, (name, task) in enumerate(PAPER_TASKS.items()):
        n = task.steps(DT)
        volts, _ = feedforward_voltages(task, DT, n, PAPER)
        r = run_open_loop(config, volts, DT, seed + 100 + i)
        ref = task.position(r.t)
        ref = ref[:, None] if r.x.ndim == 2 else ref
        episode = Episode(t=r.t, x=r.x, x_meas=r.x_meas, x_ref=ref, voltage=r.voltage, failure=None)
        out[name] = tracking_metrics(episode, task)
    return out


def paper_numbers(config: PlantConfig, seed: int = 0) -> dict[str, np.ndarray]:
    """Every number of the paper's Figs. 2-5, measured on ``config`` the paper's way.

    Keys: ``mu`` (Pa), ``fn`` (Hz), ``resonance_amplitude`` (m), ``settling_time`` (s),
    ``rising_time`` (s), and per task ``e_rms_meas:<task>``/``e_rms:<task>`` (µm), with the stair
    also ``stair2_osc``, ``stair2_steady``, ``stair2_final``, ``stair4_final`` (µm, measured).
    """
    ramps = ramp_experiments(config, seed)
    mu = sysid.fit_shear_modulus(
        [sysid.Record(t=r.t, voltage=v, x=r.x_meas) for v, r in ramps], PAPER
    )
    chirp_v, chirp = chirp_experiment(config, seed + 10)
    fn = sysid.chirp_resonance(chirp.t, chirp_v, chirp.x_meas)
    settling, rising = step_times(step_experiment(config, seed + 20)[1])
    numbers: dict[str, np.ndarray] = {
        "mu": mu,
        "fn": fn,
        "resonance_amplitude": np.max(chirp.x_meas, axis=0),
        "settling_time": settling,
        "rising_time": rising,
    }
    for name, m in feedforward_errors(config, seed).items():
        numbers[f"e_rms_meas:{name}"] = m["e_rms_meas"]
        numbers[f"e_rms:{name}"] = m["e_rms"]
        if name == "stair":
            for key in ("stair2_osc_meas", "stair2_steady_meas", "stair2_final", "stair4_final"):
                numbers[key] = m[key]
    return numbers
