"""Calibrate the digital twin to the paper's published numbers and write its defaults.

    python scripts/calibrate_twin.py [--max-iterations N] [--start {paper,committed}]

The twin is Eq. (1) plus three Maxwell branches, an amplifier lag, a 16-bit DAC, a noisy sensor
and breakdown (``dea_gym.plant.twin_config``). This script fits its free values (the equilibrium
modulus mu, the branches' moduli and times, the true M and c, the sensor noise and the amplifier
bandwidth) so that the paper's experiments, run on the twin the paper's way
(``dea_gym.experiments``), give the paper's numbers:

- the paper's identification: mu fitted from the quasi-static ramps = 562.01 kPa, the chirp's
  resonance 63.33 Hz and its amplitude 0.16 mm, the step's settling time 0.30 s;
- the paper's feedforward e_rms on the measured displacement: triangles 2.7, 3.2, 4.2 um, sines
  6.0 and 9.0 um, stair 2 11.3 um (oscillation) and 5.3 um (steady state);
- stair 4 ending above stair 2.

Residuals are log-ratios scaled by each target's tolerance, minimised by
``scipy.optimize.least_squares`` (trust region, bounds) with a finite-difference Jacobian whose
columns are simulated in one batch. During the fit the sensor has no noise and the measured e_rms is predicted as ``sqrt(e^2 + noise^2)`` (the noise is
independent of the error), so the objective is smooth; the final check simulates the noise.
The result and its residuals go to ``dea_gym/data/twin.json``, which the ``twin`` profile loads.
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares

from dea_gym.experiments import paper_numbers, run_paper_experiments
from dea_gym.physics import PAPER
from dea_gym.plant import TWIN_DATA, TWIN_FIELDS, load_twin_values, twin_config

OUT = Path(__file__).resolve().parents[1] / "dea_gym" / "data" / TWIN_DATA

E_RMS_TARGETS = {
    "triangle-1": 2.7,
    "triangle-2": 3.2,
    "triangle-3": 4.2,
    "sine-0.5hz": 6.0,
    "sine-5hz": 9.0,
}


@dataclass(frozen=True)
class Target:
    key: str
    value: float
    tolerance: float
    """Relative: a residual of 1 is a log-ratio of log(1 + tolerance)."""


TARGETS = (
    *(Target(f"e_rms_meas:{k}", v, 0.10) for k, v in E_RMS_TARGETS.items()),
    Target("stair2_osc_meas", 11.3, 0.10),
    Target("stair2_steady_meas", 5.3, 0.10),
    Target("mu", PAPER.mu, 0.005),
    Target("fn", 63.33, 0.002),
    Target("resonance_amplitude", 0.16e-3, 0.05),
    Target("settling_time", 0.30, 0.04),
)

# Free values in log space: name, start, (low, high).
# The start: three branches (fast, middle, slow) of a few % of mu each, M raised for their
# high-frequency stiffness, a few um of sensor noise and an amplifier of some 100 Hz. These values
# come from earlier runs of this script, with the middle branch made faster (and M raised to
# keep fn) because its creep had kept the step outside the 2 % band too long.
PARAMETERS = (
    ("mu", 555e3, (200e3, 700e3)),
    ("visco_mu_1", 36e3, (1e3, 400e3)),
    ("visco_tau_1", 0.059, (2e-3, 0.3)),
    ("visco_mu_2", 40e3, (1e3, 300e3)),
    ("visco_tau_2", 0.2, (0.05, 10.0)),
    ("visco_mu_3", 35e3, (1e3, 300e3)),
    ("visco_tau_3", 33.0, (3.0, 300.0)),
    ("M", 20.6e-3, (10e-3, 40e-3)),
    ("c", 0.60, (0.2, 2.0)),
    ("sensor_noise", 2.54e-6, (0.1e-6, 5e-6)),
    ("amp_bandwidth", 148.0, (30.0, 20e3)),
)
NAMES = tuple(p[0] for p in PARAMETERS)


def values_of(theta: np.ndarray) -> dict:
    """Twin values from log-parameters; ``theta`` of shape ``(n_params,)`` or ``(n_params, batch)``."""
    v = dict(zip(NAMES, np.exp(theta)))
    return {
        "mu": v["mu"],
        "M": v["M"],
        "c": v["c"],
        "visco_mu": (v["visco_mu_1"], v["visco_mu_2"], v["visco_mu_3"]),
        "visco_tau": (v["visco_tau_1"], v["visco_tau_2"], v["visco_tau_3"]),
        "sensor_noise": v["sensor_noise"],
        "amp_bandwidth": v["amp_bandwidth"],
    }


def theta_of(values: dict) -> np.ndarray:
    flat = {
        "mu": values["mu"], "M": values["M"], "c": values["c"],
        "sensor_noise": values["sensor_noise"], "amp_bandwidth": values["amp_bandwidth"],
        **{f"visco_mu_{i + 1}": m for i, m in enumerate(values["visco_mu"])},
        **{f"visco_tau_{i + 1}": t for i, t in enumerate(values["visco_tau"])},
    }
    return np.log(np.array([flat[n] for n in NAMES], dtype=float))


def residuals(numbers: dict, noise) -> np.ndarray:
    """Scaled residuals of every target, plus the stair-memory hinge; batch on the last axis."""
    rows = []
    for target in TARGETS:
        key = target.key
        if "_meas" in key:  # read by a noiseless sensor; the noise adds in quadrature
            model = np.sqrt(np.square(numbers[key]) + np.square(noise / 1e-6))
        else:
            model = numbers[key]
        rows.append(np.log(np.asarray(model) / target.value) / math.log1p(target.tolerance))
    rows.append(np.maximum(0.0, 1.0 - np.asarray(numbers["stair4_minus_stair2"]) / 1.0))  # >= 1 um
    return np.array(rows)


class BatchedObjective:
    """f(theta) and its forward-difference Jacobian, every column of which runs in one batch."""

    def __init__(self, step: float = 0.02) -> None:
        self.step = step
        self.cache: dict[bytes, tuple[np.ndarray, np.ndarray]] = {}
        self.evaluations = 0

    def _simulate(self, thetas: np.ndarray) -> np.ndarray:
        values = values_of(thetas)
        calib = dict(values, sensor_noise=np.zeros_like(values["sensor_noise"]))
        numbers = paper_numbers(run_paper_experiments(twin_config(calib)))
        self.evaluations += thetas.shape[1]
        return residuals(numbers, values["sensor_noise"])

    def _both(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        key = theta.tobytes()
        if key not in self.cache:
            cols = np.column_stack([theta] + [theta + self.step * e for e in np.eye(len(theta))])
            r = self._simulate(cols)
            f0 = r[:, 0]
            jac = (r[:, 1:] - f0[:, None]) / self.step
            self.cache = {key: (f0, jac)}
            print(f"  |r| = {np.linalg.norm(f0):.3f}  max |r_i| = {np.max(np.abs(f0)):.2f}  ({time.strftime('%H:%M:%S')})", flush=True)
        return self.cache[key]

    def fun(self, theta: np.ndarray) -> np.ndarray:
        return self._both(theta)[0]

    def jac(self, theta: np.ndarray) -> np.ndarray:
        return self._both(theta)[1]


def git_commit() -> str:
    try:
        return subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--max-iterations", type=int, default=12, help="least-squares iterations (default 12)")
    parser.add_argument("--start", choices=["paper", "committed"], default="paper", help="start from this script's guesses or from the committed twin")
    args = parser.parse_args()

    start = theta_of(load_twin_values()) if args.start == "committed" and load_twin_values() else np.log([p[1] for p in PARAMETERS])
    lower, upper = (np.log([p[2][i] for p in PARAMETERS]) for i in (0, 1))
    start = np.clip(start, lower + 1e-9, upper - 1e-9)
    objective = BatchedObjective()
    t0 = time.time()
    print(f"calibrating {len(NAMES)} values against {len(TARGETS) + 1} targets")
    fit = least_squares(objective.fun, start, jac=objective.jac, bounds=(lower, upper), x_scale="jac", max_nfev=args.max_iterations, method="trf")
    values = values_of(fit.x)

    # Final check with the simulated sensor, exactly as `dea-gym reproduce` measures.
    numbers = paper_numbers(run_paper_experiments(twin_config(values)))
    final = {t.key: float(numbers[t.key]) for t in TARGETS} | {"stair4_minus_stair2": float(numbers["stair4_minus_stair2"])}
    report = {
        "values": {k: (list(map(float, v)) if isinstance(v, tuple) else float(v)) for k, v in values.items()},
        "calibration": {
            "command": "python scripts/calibrate_twin.py " + " ".join(f"--{k.replace('_', '-')} {v}" for k, v in vars(args).items()),
            "commit": git_commit(),
            "date": time.strftime("%Y-%m-%d %H:%M:%S UTC", time.gmtime()),
            "wall_clock_s": round(time.time() - t0, 1),
            "plant_runs": objective.evaluations,
            "optimizer": {"status": int(fit.status), "message": fit.message, "cost": float(fit.cost), "nfev": int(fit.nfev)},
            "targets": {t.key: {"paper": t.value, "tolerance": t.tolerance} for t in TARGETS},
            "fit_residuals": dict(zip([t.key for t in TARGETS] + ["stair_memory_hinge"], map(float, fit.fun))),
            "measured_with_sensor": final,
        },
    }
    assert set(values) == set(TWIN_FIELDS)
    OUT.write_text(json.dumps(report, indent=2) + "\n")
    print(json.dumps(report, indent=2))
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
