"""The paper's experiments, run on any plant (or batch of plants), and the numbers it reports.

Each experiment applies a voltage program open loop, through the plant's DAC, amplifier and sensor,
and reads the sensor, as the rig did. :func:`paper_numbers` turns the records into every number of
Figs. 2-5 of Gu et al. (APL 2015), with the paper's own procedure:

- mu, by fitting the static curve of Eq. (1) to the quasi-static ramps at 0.1 and 0.02 kV/s
  (up to 4 kV and back), on the measured displacement;
- fn and the resonance amplitude, from the 1 -> 100 Hz chirp ``1 kV (1 + sin phi)`` (peak of the
  empirical transfer function from V^2 to x, and the peak measured displacement);
- the settling time and the rising time (the time of the first peak, as in the paper's inset) of
  a step to 3857 V (110 um in the paper's model), on the true displacement (the paper read them
  off a plot, through its sensor noise). The paper says its experiment and its Eq. (1) simulation
  agree on about 0.30 s and that the oscillation "disappears after 0.3-0.4 s", so settling is
  timed on the oscillation, not on a band around the final value (which slow creep would hold
  open): the time after which the oscillation's amplitude (half the peak-to-peak displacement over
  a sliding window of one natural period, 16 ms, timed at the window's centre; the crossing
  interpolated) stays below 0.25 % of the final value (the mean of the last 0.2 s of a 2 s
  record). Eq. (1) with the paper's parameters settles in 0.30 s by this definition (a 2 % band
  around the final value would give 0.19 s);
- the paper's feedforward (Eq. (2), paper parameters) on the six paper tasks: e_rms on the true
  and on the measured displacement, and the stair's per-stair figures.

The identification and the feedforward take the paper's Eq. (1) for the plant's; a lab's rig (a
profile file) has its own, identified on its records (``run_paper_experiments(..., p=...)``).

Every experiment of every plant of a batch runs in one batched simulation (the plant's array
fields tiled over the experiments), which is what makes the twin's calibration affordable.
"""

from __future__ import annotations

from dataclasses import dataclass, fields, is_dataclass, replace
from typing import Any

import numpy as np

from dea_gym import sysid
from dea_gym.evaluation import Episode, tracking_metrics
from dea_gym.physics import PAPER, model
from dea_gym.physics.feedforward import feedforward_voltages
from dea_gym.physics.params import MembraneParams
from dea_gym.plant import Plant, PlantConfig, Response, run_open_loop
from dea_gym.tasks import PAPER_TASKS, VoltageChirp, VoltageRamp, VoltageStep

RAMP_RATES = (100.0, 20.0)
"""The paper's quasi-static ramp rates, V/s (Fig. 2(b))."""
RAMP_PEAK = 4000.0
"""Peak of the quasi-static ramps, V (about the 110 um range)."""
RAMP_DT = 0.02
"""Sample period of the quasi-static ramps, s."""
RAMP_SUBSTEPS = 4
"""RK4 substeps per ramp sample (5 ms: stable for the 63 Hz mode; a slow ramp excites no dynamics)."""
STEP_LEVEL = float(model.static_voltage(110e-6, PAPER))
"""Voltage of the step experiment: the static voltage of 110 um in the paper's model (3857 V)."""
STEP_DURATION = 2.0
"""Length of the step record, s."""
SETTLING_AMPLITUDE = 0.0025
"""Settling threshold of the oscillation's amplitude, a fraction of the final value (0.28 um of
the 110 um step, about three steps of the sensor's resolution): the level at which the paper's
Eq. (1) settles in the paper's 0.30 s."""
SETTLING_WINDOW = 16
"""Samples (of ``DT``) over which the oscillation's amplitude is taken: one natural period
(1 / 63.33 Hz = 15.8 ms)."""
DT = 1e-3
"""Control period of the dynamic experiments, s."""


@dataclass
class PaperRun:
    """The records of all the paper's experiments on one plant or a batch (``(n, batch)`` arrays),
    and the ``model`` the identification and the feedforward took for the plant's Eq. (1)."""

    ramps: list[tuple[np.ndarray, Response]]
    chirp: tuple[np.ndarray, Response]
    step: tuple[np.ndarray, Response]
    feedforward: dict[str, tuple[np.ndarray, Response]]
    model: MembraneParams = PAPER


def identification_programs(
    dt: float = DT, ramp_dt: float = RAMP_DT, step_level: float = STEP_LEVEL
) -> dict[str, tuple[float, np.ndarray]]:
    """The paper's identification signals, name -> (sample period s, voltages V, each held over its
    period): the chirp and the step at ``dt``, then the quasi-static ramps (``ramp-100``,
    ``ramp-20``: V/s) at ``ramp_dt``."""
    chirp = VoltageChirp()
    t = np.arange(round(chirp.duration / dt)) * dt
    programs = {"chirp": (dt, chirp(t + 0.5 * dt))}
    step = VoltageStep(level=step_level, duration=STEP_DURATION)
    programs["step"] = (dt, step(np.arange(round(STEP_DURATION / dt)) * dt))
    for rate in RAMP_RATES:
        ramp = VoltageRamp(rate=rate, peak=RAMP_PEAK)
        t = np.arange(round(ramp.duration / ramp_dt)) * ramp_dt
        programs[f"ramp-{rate:g}"] = (ramp_dt, ramp(t + 0.5 * ramp_dt))
    return programs


def _programs(p: MembraneParams) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """The voltage programs: (dynamic experiments at ``DT``, ramps at ``RAMP_DT``), the step to
    110 um and the feedforward by Eq. (2) of the model ``p``."""
    signals = identification_programs(step_level=float(model.static_voltage(110e-6, p)))
    dynamic = {name: signals.pop(name)[1] for name in ("chirp", "step")}
    for name, task in PAPER_TASKS.items():
        dynamic[name] = feedforward_voltages(task, DT, task.steps(DT), p)[0]
    return dynamic, {name: volts for name, (_, volts) in signals.items()}


def _tile(obj: Any, n_exp: int) -> Any:
    """``obj`` (a configuration) with every array field repeated for ``n_exp`` experiments each."""
    if is_dataclass(obj):
        return replace(obj, **{f.name: _tile(getattr(obj, f.name), n_exp) for f in fields(obj) if f.init})
    if isinstance(obj, tuple):
        return tuple(_tile(v, n_exp) for v in obj)
    if isinstance(obj, np.ndarray) and obj.ndim:
        return np.repeat(obj, n_exp)
    return obj


def run_together(
    config: PlantConfig, programs: dict[str, np.ndarray], dt: float, seed: int
) -> dict[str, tuple[np.ndarray, Response]]:
    """Run every program (voltages V, one per period of ``dt``; of any lengths) on every plant of
    ``config`` (one plant, or a batch with array fields) in one batched simulation: program name ->
    (its voltages, the :class:`Response`, its arrays of shape ``(n,)`` or ``(n, batch)``)."""
    shape = Plant(config).batch_shape
    single = not shape
    if single:  # a batch of one plant, so that its experiments can run side by side
        config = replace(config, membrane=config.membrane.replace(mu=np.array([config.membrane.mu])))
    n_batch = shape[0] if shape else 1
    names = list(programs)
    n_exp = len(names)
    length = max(len(v) for v in programs.values())
    volts = np.zeros((length, n_batch, n_exp))
    for j, name in enumerate(names):
        volts[: len(programs[name]), :, j] = programs[name][:, None]
    r = run_open_loop(_tile(config, n_exp), volts.reshape(length, n_batch * n_exp), dt, seed)
    out = {}
    for j, name in enumerate(names):
        n = len(programs[name])

        def cut(a, j=j, n=n):
            a = a.reshape(length, n_batch, n_exp)[:n, :, j]
            return a[:, 0] if single else a

        out[name] = (programs[name], Response(t=r.t[:n], x=cut(r.x), x_meas=cut(r.x_meas), voltage=cut(r.voltage)))
    return out


def run_paper_experiments(config: PlantConfig, seed: int = 0, p: MembraneParams = PAPER) -> PaperRun:
    """Every experiment of the paper on ``config`` (a plant, or a batch with array fields), with
    ``p`` as the plant's Eq. (1) (default the paper's identified parameters; a profile file's rig:
    :func:`dea_gym.plant.profile_model`)."""
    dynamic, ramps = _programs(p)
    d = run_together(config, dynamic, DT, seed)
    r = run_together(replace(config, substeps=RAMP_SUBSTEPS), ramps, RAMP_DT, seed + 1)
    return PaperRun(
        ramps=list(r.values()),
        chirp=d.pop("chirp"),
        step=d.pop("step"),
        feedforward=d,
        model=p,
    )


def step_times(response: Response) -> tuple[Any, Any]:
    """(settling time s, rising time s) of a step response on the true displacement; see the
    module docstring for the definitions."""
    t = response.t
    x = response.x.reshape(len(t), -1)  # one column per plant
    final = x[t >= t[-1] - 0.2].mean(axis=0)
    windows = np.lib.stride_tricks.sliding_window_view(x, SETTLING_WINDOW, axis=0)  # (n - w + 1, plants, w)
    amplitude = 0.5 * (windows.max(axis=-1) - windows.min(axis=-1))
    threshold = SETTLING_AMPLITUDE * np.abs(final)
    outside = amplitude > threshold
    last = len(outside) - 1 - np.argmax(outside[::-1], axis=0)  # last window still oscillating
    nxt = np.minimum(last + 1, len(outside) - 1)
    columns = np.arange(x.shape[1])
    a0, a1 = amplitude[last, columns], amplitude[nxt, columns]
    frac = np.clip((a0 - threshold) / np.where(a0 > a1, a0 - a1, 1.0), 0.0, 1.0)  # the crossing, interpolated
    centre = t[SETTLING_WINDOW // 2 :]
    settling = np.where(outside.any(axis=0), centre[last] + frac * (centre[nxt] - centre[last]), 0.0)
    rising = t[np.argmax(np.diff(x, axis=0) < 0, axis=0)]
    if response.x.ndim == 1:
        return float(settling[0]), float(rising[0])
    return settling, rising


def paper_numbers(run: PaperRun) -> dict[str, Any]:
    """Every number of the paper's Figs. 2-5, measured from ``run`` the paper's way.

    Keys: ``mu`` (Pa), ``fn`` (Hz), ``resonance_amplitude`` (m), ``settling_time`` (s),
    ``rising_time`` (s); per paper task ``e_rms_meas:<task>`` and ``e_rms:<task>`` (µm); for the
    stair ``stair2_osc_meas``, ``stair2_steady_meas``, ``stair2_final``, ``stair4_final`` (µm).
    """
    mu = sysid.fit_shear_modulus(
        [sysid.Record(t=r.t, voltage=v, x=r.x_meas, source="ramp") for v, r in run.ramps], run.model
    )
    chirp_v, chirp = run.chirp
    settling, rising = step_times(run.step[1])
    peak = np.max(chirp.x_meas, axis=0)
    numbers: dict[str, Any] = {
        "mu": mu,
        "fn": sysid.chirp_resonance(chirp.t, chirp_v, chirp.x_meas),
        "resonance_amplitude": float(peak) if np.ndim(peak) == 0 else peak,
        "settling_time": settling,
        "rising_time": rising,
    }
    for name, (_, r) in run.feedforward.items():
        task = PAPER_TASKS[name]
        ref = task.position(r.t)
        episode = Episode(
            t=r.t, x=r.x, x_meas=r.x_meas, x_ref=ref if r.x.ndim == 1 else ref[:, None], voltage=r.voltage, failure=None
        )
        m = tracking_metrics(episode, task)
        numbers[f"e_rms_meas:{name}"] = m["e_rms_meas"]
        numbers[f"e_rms:{name}"] = m["e_rms"]
        if name == "stair":
            for key in (
                "stair2_osc_meas",
                "stair2_steady_meas",
                "stair2_osc",
                "stair2_steady",
                "stair2_final",
                "stair4_final",
            ):
                numbers[key] = m[key]
            numbers["stair4_minus_stair2"] = m["stair4_final"] - m["stair2_final"]
    return numbers
