"""Calibrate the ensemble of digital twins to the paper, holding part of it out for validation.

    python scripts/calibrate_twin.py [--member twin|twin-offset|twin-creep|all] [--starts K] [--max-nfev N] [--out DIR]

Each twin is Eq. (1) plus three Maxwell branches, the rig's hardware (``dea_gym/data/hardware.json``:
DAC, amplifier and sensor from their data sheets, or marked as assumptions) and breakdown
(``dea_gym.plant.twin_config``). The paper cannot tell apart how its errors split between model
error and measurement error, so each member of the ensemble reads that in its own way (``MEMBERS``)
and fits only what its reading leaves free: the equilibrium modulus mu, the branches' moduli and
times, the true M and c, and the sensor noise or zero error where the reading says so.

What is fitted (``dea_gym.reproduce.FITTED``): the paper's identification, run on the twin the
paper's way (``dea_gym.experiments``): mu from the quasi-static ramps = 562.01 kPa, the chirp's
resonance at 63.33 Hz with 0.16 mm, and the step's settling time equal to that of the paper's
Eq. (1) (the paper: experiment and simulation agree); and four of the paper's seven feedforward
errors (measured displacement): triangle-1, triangle-3, sine-5hz and stair 2's oscillation; plus
stair 4 ending above stair 2. Held out (``dea_gym.reproduce.HELD_OUT``): triangle-2, sine-0.5hz and
stair 2's steady state, which the calibrated twin predicts.

Residuals are log-ratios scaled by each target's tolerance (half its acceptance band), minimised by
the optimiser every twin's calibration shares (``dea_gym.calibration.optimizer``, as ``dea-gym
calibrate`` fits a lab's records): ``scipy.optimize.least_squares`` (trust region, bounds, to its
own convergence tests or ``--max-nfev``) with a forward-difference Jacobian whose columns are
simulated in one batch, from ``--starts`` points (the declared one and uniform draws inside the log
bounds) for each sensor latency of hardware.json's range (a whole number of periods, so searched,
not fitted), keeping the lowest cost. During the fit the sensor has no white noise and the measured e_rms is
predicted as ``sqrt(e^2 + noise^2)`` (the noise is independent of the error; a zero error is not,
so it is simulated), which keeps the objective smooth; the final check simulates the noise exactly
as ``dea-gym reproduce`` measures. Each member goes to ``dea_gym/data/<member>.json`` (or ``--out DIR``), which its
profile loads; the file records the reading, what was fitted and fixed (with sources), the
optimiser's status and every fitted and held-out number.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import subprocess
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from dea_gym.calibration import optimizer
from dea_gym.calibration.optimizer import Free
from dea_gym.experiments import paper_numbers, run_paper_experiments
from dea_gym.plant import HARDWARE, HARDWARE_DATA, TWIN_FIELDS, TWIN_MEMBERS, twin_config
from dea_gym.reproduce import FITTED, FITTED_BAND, HELD_OUT, ROWS, nominal_settling

DATA = Path(__file__).resolve().parents[1] / "dea_gym" / "data"

NOMINAL_SETTLING = nominal_settling()
"""The settling time of the paper's Eq. (1) with the paper's parameters, s: each twin's target."""

TOLERANCES = {"mu": 0.025, "fn": 0.005, "resonance_amplitude": 0.075, "settling_time": 0.075}
"""Relative tolerance of each identification target, half its acceptance band
(``dea_gym.reproduce.ROWS``): a residual of 1 is a log-ratio of log(1 + tolerance)."""
TRACKING_TOLERANCE = FITTED_BAND / 2
"""The fitted feedforward errors' tolerance, half their band."""


@dataclass(frozen=True)
class Target:
    key: str
    value: float
    tolerance: float


TARGETS = tuple(
    Target(
        r.key,
        NOMINAL_SETTLING if r.key == "settling_time" else r.paper / r.scale,
        TOLERANCES.get(r.key, TRACKING_TOLERANCE),
    )
    for r in ROWS
    if r.key in FITTED
)


COMMON = (
    Free("mu", 556e3, 200e3, 700e3),
    Free("visco_mu_1", 30e3, 1e3, 400e3),
    Free("visco_tau_1", 0.05, 2e-3, 0.3),
    Free("visco_mu_2", 20e3, 1e3, 300e3),
    Free("visco_tau_2", 0.5, 0.05, 10.0),
    Free("visco_mu_3", 35e3, 1e3, 300e3),
    Free("visco_tau_3", 30.0, 3.0, 300.0),
    Free("M", 20e-3, 10e-3, 40e-3),
    Free("c", 0.6, 0.2, 2.0),
)
"""What every member fits: the membrane's equilibrium modulus, three branches (fast, middle, slow)
and the true M and c. Starts: a few % of mu per branch, M raised for the branches' stiffness at
the resonance; bounds wide around them."""


LATENCIES = tuple(range(HARDWARE["sensor_latency"][0], HARDWARE["sensor_latency"][1] + 1))
"""The sensor latencies each member is fitted with (whole control periods; hardware.json's range):
the one of lowest cost is kept."""


@dataclass(frozen=True)
class Member:
    """One reading of what the paper cannot decide: the values it fits and those it fixes."""

    reading: str
    free: tuple[Free, ...]
    fixed: dict[str, tuple[float, str]] = field(default_factory=dict)
    """Name -> (value, source)."""


MEMBERS = {
    "twin": Member(
        reading=(
            "white noise: the amplitude-independent part of the paper's errors (about 2.3 um: e^2 = a^2 + (bA)^2 fits "
            "the triangles) is white noise on the measurement, e.g. electrical pickup on the sensor's analog line; "
            "its level is fitted (the ILD1700's own noise is some 0.15 um)"
        ),
        free=(*COMMON, Free("sensor_noise", 2.5e-6, 0.15e-6, 5e-6)),
        fixed={"sensor_offset": (0.0, "assumption: the sensor is zeroed at rest")},
    ),
    "twin-offset": Member(
        reading=(
            "zero error: the amplitude-independent part is a constant error of the sensor's zero (its linearity "
            "error over the 0-110 um window, a zeroing error, thermal drift since zeroing: the ILD1700's linearity "
            "of < 0.08-0.1 % FSO alone allows 1.6-2 um); the white noise is the data sheet's"
        ),
        free=(*COMMON, Free("sensor_offset", 2.0e-6, -4e-6, 4e-6, log=False)),
        fixed={"sensor_noise": (HARDWARE["sensor_noise"], f"{HARDWARE_DATA}: sensor_noise (data sheet level)")},
    ),
    "twin-creep": Member(
        reading=(
            "stronger creep: less of the amplitude-independent part is white noise (1.75 um rms, some 70 % of twin's), "
            "the rest is model error, which the fit puts into the viscoelastic branches (stronger creep than twin's). "
            "With half of twin's noise (1.25 um) the calibration left stair 2's oscillation 23 % above the paper"
        ),
        free=COMMON,
        fixed={
            "sensor_noise": (1.75e-6, "assumption: about 70 % of twin's fitted noise"),
            "sensor_offset": (0.0, "assumption: zeroed at rest"),
        },
    ),
}


def values_of(member: Member, theta: np.ndarray, latency: int) -> dict[str, Any]:
    """Twin values from the fit's variables ``theta``, of shape ``(n_free,)`` or ``(n_free, batch)``,
    with a sensor latency of ``latency`` periods."""
    v = {f.name: f.from_x(x) for f, x in zip(member.free, theta, strict=True)}
    batch = np.shape(theta)[1:]
    v |= {k: np.full(batch, value) if batch else value for k, (value, _) in member.fixed.items()}
    return {
        "mu": v["mu"],
        "M": v["M"],
        "c": v["c"],
        "visco_mu": (v["visco_mu_1"], v["visco_mu_2"], v["visco_mu_3"]),
        "visco_tau": (v["visco_tau_1"], v["visco_tau_2"], v["visco_tau_3"]),
        "sensor_noise": v["sensor_noise"],
        "sensor_offset": v["sensor_offset"],
        "sensor_latency": latency,
    }


def residuals(numbers: dict, noise) -> np.ndarray:
    """Scaled residuals of every fitted target, plus the stair-memory hinge; batch on the last axis."""
    rows = []
    for target in TARGETS:
        model = numbers[target.key]
        if "_meas" in target.key:  # read without white noise; the noise adds in quadrature
            model = np.sqrt(np.square(model) + np.square(noise / 1e-6))
        rows.append(np.log(np.asarray(model) / target.value) / math.log1p(target.tolerance))
    rows.append(np.maximum(0.0, 1.0 - np.asarray(numbers["stair4_minus_stair2"]) / 1.0))  # >= 1 um
    return np.array(rows)


def residuals_at(member: Member, latency: int):
    """The batched residual function of ``member`` at a sensor latency of ``latency`` periods: the
    variables of shape ``(n_free, batch)`` -> :func:`residuals`, simulated in one batch (without the
    sensor's white noise, which :func:`residuals` adds in quadrature)."""

    def simulate(thetas: np.ndarray) -> np.ndarray:
        values = values_of(member, thetas, latency)
        quiet = dict(values, sensor_noise=np.zeros_like(values["sensor_noise"]))
        numbers = paper_numbers(run_paper_experiments(twin_config(quiet)))
        return residuals(numbers, values["sensor_noise"])

    return simulate


def git_commit() -> str:
    try:
        return subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, check=True
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def calibrate(name: str, max_nfev: int, starts: int) -> dict[str, Any]:
    """Fit member ``name`` for every latency of :data:`LATENCIES`, each from ``starts`` starting
    points (the declared one, then uniform draws inside the (log) bounds from a fixed seed), and
    keep the lowest cost; its report (what ``dea_gym/data/<name>.json`` holds)."""
    member = MEMBERS[name]
    t0 = time.time()
    print(
        f"{name}: {len(member.free)} values against {len(TARGETS) + 1} targets; "
        f"settling target {NOMINAL_SETTLING:.4f} s (nominal's)"
    )
    labels = [t.key for t in TARGETS] + ["hinge"]
    search = optimizer.fit(
        member.free, lambda latency: residuals_at(member, latency), LATENCIES, starts, max_nfev, labels
    )
    fit = search.best
    values = values_of(member, fit.x, fit.latency)
    numbers = paper_numbers(
        run_paper_experiments(twin_config(values))
    )  # with the sensor's noise, as `dea-gym reproduce`
    measured = {r.key: float(numbers[r.key]) for r in ROWS} | {
        "stair4_minus_stair2": float(numbers["stair4_minus_stair2"])
    }
    free_values = optimizer.fitted_values(member.free, fit.x)
    return {
        "reading": member.reading,
        "values": {
            k: (list(map(float, v)) if isinstance(v, tuple) else v if isinstance(v, int) else float(v))
            for k, v in values.items()
        },
        "fitted": free_values,
        "fixed": {k: {"value": v, "source": s} for k, (v, s) in member.fixed.items()},
        "searched": {
            "sensor_latency": {
                "value": fit.latency,
                "over": list(LATENCIES),
                "source": f"{HARDWARE_DATA}: sensor_latency",
            }
        },
        "calibration": {
            "command": f"python scripts/calibrate_twin.py --member {name} --max-nfev {max_nfev} --starts {starts}",
            "commit": git_commit(),
            "date": time.strftime("%Y-%m-%d %H:%M:%S UTC", time.gmtime()),
            "wall_clock_s": round(time.time() - t0, 1),
            "plant_runs": search.plant_runs,
            "hardware_sha256": hashlib.sha256((DATA / HARDWARE_DATA).read_bytes()).hexdigest(),
            "optimizer": optimizer.optimizer_status(member.free, search),
            "targets": {t.key: {"value": t.value, "tolerance": t.tolerance} for t in TARGETS},
            "held_out": list(HELD_OUT),
            "fit_residuals": dict(
                zip([t.key for t in TARGETS] + ["stair_memory_hinge"], map(float, fit.fun), strict=True)
            ),
            "measured_with_sensor": measured,
        },
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--member", choices=[*MEMBERS, "all"], default="all", help="which twin to calibrate (default all)"
    )
    parser.add_argument("--max-nfev", type=int, default=100, help="most objective evaluations per start (default 100)")
    parser.add_argument(
        "--starts",
        type=int,
        default=1,
        help="starting points per member and latency, the best kept (default 1: the declared start)",
    )
    parser.add_argument(
        "--out",
        type=Path,
        default=DATA,
        help="folder of the calibration files (default dea_gym/data, what the profiles load)",
    )
    args = parser.parse_args()
    assert set(MEMBERS) == set(TWIN_MEMBERS), "every profile of dea_gym.plant.TWIN_MEMBERS needs a reading here"
    for name in MEMBERS if args.member == "all" else [args.member]:
        report = calibrate(name, args.max_nfev, args.starts)
        assert set(report["values"]) == set(TWIN_FIELDS)
        out = args.out / TWIN_MEMBERS[name]
        out.write_text(json.dumps(report, indent=2) + "\n")
        print(
            json.dumps(
                {k: report[k] for k in ("values", "fitted")} | {"optimizer": report["calibration"]["optimizer"]},
                indent=2,
            )
        )
        print(f"wrote {out}")


if __name__ == "__main__":
    main()
