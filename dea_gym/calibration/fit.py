"""Fitting a twin of a lab's rig to its records, with the model family and the optimiser of the
paper's twins.

Two steps, as for the paper's rig:

1. **The identified model** (:func:`identify_model`): the paper's procedure (:mod:`dea_gym.sysid`),
   Eq. (1) with the rig's geometry and permittivity: mu from the quasi-static ramps, M and c from the
   chirp. This is what an agent is told of the rig (``AgentContext.model``), as the paper's
   identified parameters are on the paper's rig; it also starts the twin's fit.
2. **The twin** (:func:`calibrate`): Eq. (1) plus three Maxwell branches inside the rig's hardware
   (:func:`dea_gym.plant.twin_config`), its equilibrium modulus, branches, M and c fitted to every
   sample of every record but those held out, by :mod:`dea_gym.calibration.optimizer` for each
   sensor latency of the rig file's range. A record's residuals are its samples' differences between
   the measured and the simulated displacement (the twin without its sensor's noise and rounding),
   in µm, divided by the square root of its length: the cost is half the sum of the records' mean
   square misfits, so a long ramp weighs as much as a short step. The sensor's noise is then the
   rms misfit of the fitted samples (less the rounding's ``resolution^2 / 12``): the part of the
   records the twin cannot predict. The sensor's zero error is taken as 0 (it is zeroed at rest).

:attr:`Calibration.standard_errors` are the fitted values' standard errors from the sensor's noise
alone (the Gauss-Newton covariance at the optimum, with each record's weight): what the noise of
these records allows, not the model's error.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from dea_gym import sysid
from dea_gym.calibration import optimizer
from dea_gym.calibration.optimizer import Free, Search
from dea_gym.calibration.records import RigRecord
from dea_gym.calibration.rig import Rig
from dea_gym.experiments import run_together
from dea_gym.physics.model import linear_stiffness
from dea_gym.physics.params import MembraneParams
from dea_gym.plant import PlantConfig, twin_config, without_effects

UM = 1e-6
BRANCHES = ((0.05, 0.05, 2e-3, 0.3), (0.04, 0.5, 0.05, 10.0), (0.06, 30.0, 3.0, 300.0))
"""The three Maxwell branches' starts and bounds (fast, middle, slow), as the paper's twins': the
modulus a fraction of the identified mu (bounds 0.1 % to 100 % of it), the relaxation time (s) and
its bounds."""
NOISE_SEED = 0
"""Seed of the sensor noise of the twin's predicted records."""


def identify_model(rig: Rig, records: Sequence[RigRecord]) -> MembraneParams:
    """Eq. (1) with ``rig``'s geometry and the paper's identification on ``records``: mu from the
    ramps (:func:`dea_gym.sysid.fit_shear_modulus`), then M and c from the chirp
    (:func:`dea_gym.sysid.fit_mass_damping`)."""
    mu = sysid.fit_shear_modulus([r.record for r in records if r.kind == "ramp"], rig.membrane)
    chirp = next(r.record for r in records if r.kind == "chirp")
    M, c = sysid.fit_mass_damping(chirp, mu, rig.membrane)
    return rig.membrane.replace(mu=mu, M=M, c=c)


def free_values(model: MembraneParams) -> tuple[Free, ...]:
    """What the twin's fit frees, started from the identified ``model``: mu (a tenth below the
    identified one, which the slow branch stiffens; bounds 0.3-1.5x), the branches of
    :data:`BRANCHES`, M (a tenth above, for the branches' stiffness at the resonance; 0.5-2x) and c
    (0.3-3x)."""
    mu = model.mu
    branches = []
    for i, (share, tau, tau_low, tau_high) in enumerate(BRANCHES, start=1):
        branches += [Free(f"visco_mu_{i}", share * mu, 1e-3 * mu, mu), Free(f"visco_tau_{i}", tau, tau_low, tau_high)]
    return (
        Free("mu", 0.9 * mu, 0.3 * mu, 1.5 * mu),
        *branches,
        Free("M", 1.1 * model.M, 0.5 * model.M, 2.0 * model.M),
        Free("c", model.c, 0.3 * model.c, 3.0 * model.c),
    )


def values_of(free: Sequence[Free], theta: np.ndarray, latency: int) -> dict[str, Any]:
    """The twin's values (:data:`dea_gym.plant.TWIN_FIELDS`) at the variables ``theta`` of ``free``
    (shape ``(n_free,)`` or ``(n_free, batch)``), with a sensor latency of ``latency`` periods and no
    noise (:func:`calibrate` sets it)."""
    v = {f.name: f.from_x(x) for f, x in zip(free, theta, strict=True)}
    n = len(BRANCHES)
    return {
        "mu": v["mu"],
        "M": v["M"],
        "c": v["c"],
        "visco_mu": tuple(v[f"visco_mu_{i}"] for i in range(1, n + 1)),
        "visco_tau": tuple(v[f"visco_tau_{i}"] for i in range(1, n + 1)),
        "sensor_noise": 0.0,
        "sensor_offset": 0.0,
        "sensor_latency": latency,
    }


QUASI_STATIC_STEP = 1.0
"""The largest RK4 step of a record sampled slower than the control period (a quasi-static ramp),
in radians of the twin's fastest natural frequency (its branches counted as springs): well inside
RK4's stability limit of 2.8 (the paper's own ramp experiments step 2.0 of the twin's)."""


def substeps(config: PlantConfig, dt: float, m: int) -> int:
    """RK4 substeps of a record sampled every ``dt`` = ``m`` control periods on ``config``: the
    control period's own for ``m = 1``, else enough for :data:`QUASI_STATIC_STEP`."""
    if m == 1:
        return config.substeps
    p = config.membrane
    omega = np.sqrt(linear_stiffness(p) * (p.mu + sum(p.visco_mu)) / p.mu / p.M)
    return max(config.substeps, math.ceil(dt * float(np.max(omega)) / QUASI_STATIC_STEP))


def simulate(rig: Rig, config: PlantConfig, records: Sequence[RigRecord], seed: int = NOISE_SEED) -> dict[str, Any]:
    """Each record's voltages run open loop on ``config`` (one plant or a batch), record name -> the
    sensor's reading, shape ``(n,)`` or ``(n, batch)``. Records sampled every ``m`` control periods
    run with :func:`substeps` and the latency rounded to their samples (a ramp's is 0)."""
    readings = {}
    periods = sorted({round(r.dt / rig.control_period) for r in records})
    for m in periods:
        group = [r for r in records if round(r.dt / rig.control_period) == m]
        sensor = replace(config.sensor, latency=round(config.sensor.latency / m))
        dt = m * rig.control_period
        run = run_together(
            replace(config, substeps=substeps(config, dt, m), sensor=sensor),
            {r.name: r.record.voltage for r in group},
            dt,
            seed + m,
        )
        readings |= {name: response.x_meas for name, (_, response) in run.items()}
    return readings


@dataclass
class Calibration:
    """A twin fitted to a rig's records (:func:`calibrate`)."""

    rig: Rig
    records: list[RigRecord]
    held_out: tuple[str, ...]
    """The names of the records not fitted: the twin predicts them."""
    model: MembraneParams
    """Eq. (1) identified the paper's way (:func:`identify_model`)."""
    values: dict[str, Any]
    """The twin's values (:data:`dea_gym.plant.TWIN_FIELDS`, SI units)."""
    free: tuple[Free, ...]
    search: Search
    standard_errors: dict[str, float]
    """Each fitted value's standard error from the sensor's noise, relative (of its log)."""
    quiet: dict[str, np.ndarray]
    """Each record's displacement as the twin predicts it without the sensor's noise, m."""
    predicted: dict[str, np.ndarray]
    """Each record as the twin's sensor reads it (noise seeded :data:`NOISE_SEED`), m."""
    wall_clock_s: float


def default_held_out(records: Sequence[RigRecord]) -> tuple[str, ...]:
    """The last tracking record, by name: what a calibration holds out unless told."""
    tracks = [r.name for r in records if r.kind == "track"]
    if not tracks:
        raise ValueError("no tracking record to hold out: name the records to hold out")
    return (tracks[-1],)


def calibrate(
    rig: Rig,
    records: Sequence[RigRecord],
    held_out: Sequence[str] | None = None,
    starts: int = 1,
    max_nfev: int = 100,
) -> Calibration:
    """Fit a twin of ``rig`` to ``records`` but those named in ``held_out`` (default
    :func:`default_held_out`; at least one), from ``starts`` starting points per latency of the rig
    file's range, each to the optimiser's convergence or ``max_nfev`` evaluations."""
    t0 = time.time()
    records = list(records)
    names = [r.name for r in records]
    held_out = default_held_out(records) if held_out is None else tuple(dict.fromkeys(held_out))
    unknown = [n for n in held_out if n not in names]
    if unknown or not held_out:
        raise ValueError(f"held out records must be one or more of {names}; got {list(held_out)}")
    fitted = [r for r in records if r.name not in held_out]
    if not any(r.kind == "ramp" for r in fitted) or not any(r.kind == "chirp" for r in fitted):
        raise ValueError("the ramps and the chirp identify the model: hold out a step or a tracking record instead")
    model = identify_model(rig, fitted)
    free = free_values(model)
    measured = {r.name: r.record.x for r in records}
    weights = {r.name: 1.0 / (UM * np.sqrt(len(r.record.x))) for r in fitted}

    def residuals_at(latency: int):
        def residuals(thetas: np.ndarray) -> np.ndarray:
            quiet = quiet_config(rig, values_of(free, thetas, latency))
            readings = simulate(rig, quiet, fitted)
            return np.concatenate([(readings[n] - measured[n][:, None]) * w for n, w in weights.items()])

        return residuals

    labels = [f"{r.name}[{i}]" for r in fitted for i in range(len(r.record.x))]
    search = optimizer.fit(free, residuals_at, rig.latencies, starts, max_nfev, labels)
    best = search.best
    values = values_of(free, best.x, best.latency)
    quiet = simulate(rig, quiet_config(rig, values), records)
    misfit = np.concatenate([quiet[r.name] - measured[r.name] for r in fitted])
    rounding = rig.hardware["sensor_resolution"] ** 2 / 12.0
    values["sensor_noise"] = float(np.sqrt(max(0.0, float(np.mean(misfit**2)) - rounding)))
    config = twin_config(values, rig.hardware, rig.membrane)
    return Calibration(
        rig=rig,
        records=records,
        held_out=held_out,
        model=model,
        values=values,
        free=free,
        search=search,
        standard_errors=standard_errors(free, best.jac, fitted, float(np.mean(misfit**2))),
        quiet=quiet,
        predicted=simulate(rig, config, records),
        wall_clock_s=time.time() - t0,
    )


def quiet_config(rig: Rig, values: dict[str, Any]) -> PlantConfig:
    """The twin of ``values`` without its sensor's noise and rounding: what the fit compares."""
    return without_effects(twin_config(values, rig.hardware, rig.membrane), ("sensor_noise", "sensor_resolution"))


def standard_errors(
    free: Sequence[Free], jac: np.ndarray, fitted: Sequence[RigRecord], variance: float
) -> dict[str, float]:
    """The standard error of each fitted value (of its log: a relative error) from white measurement
    noise of ``variance`` (m^2) on every sample: the sandwich ``A^-1 B A^-1`` of the weighted
    Gauss-Newton covariance, ``A = J^T J``, ``B = J^T S J``, ``S`` each residual's variance."""
    s2 = np.concatenate([np.full(len(r.record.x), variance / (UM**2 * len(r.record.x))) for r in fitted])
    a_inv = np.linalg.pinv(jac.T @ jac)
    cov = a_inv @ ((jac * s2[:, None]).T @ jac) @ a_inv
    return {f.name: float(np.sqrt(max(cov[i, i], 0.0))) for i, f in enumerate(free)}
