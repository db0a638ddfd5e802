"""The optimiser of every twin's calibration: the paper's twins (``scripts/calibrate_twin.py``) and a
lab's (:func:`dea_gym.calibration.fit.calibrate`).

Scaled residuals are minimised by ``scipy.optimize.least_squares`` (trust region reflective, bounds,
to its own convergence tests or ``max_nfev``) with a forward-difference Jacobian whose columns are
simulated in one batch (:class:`BatchedObjective`). The fit starts from the declared point and
``starts - 1`` uniform draws inside the (log) bounds, for each sensor latency of a range (a whole
number of periods, so searched, not fitted), and the lowest cost is kept (:func:`fit`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.optimize import OptimizeResult, least_squares


@dataclass(frozen=True)
class Free:
    """A fitted value: its start and bounds (SI units); fitted in log space unless ``log`` is false."""

    name: str
    start: float
    low: float
    high: float
    log: bool = True

    def to_x(self, value: float) -> float:
        """The optimiser's variable for ``value``."""
        return math.log(value) if self.log else value

    def from_x(self, x):
        """The value of the optimiser's variable ``x`` (a number or an array)."""
        return np.exp(x) if self.log else x


class BatchedObjective:
    """f(theta) and its forward-difference Jacobian, every column of which runs in one batch.

    ``residuals(thetas)`` maps the variables of shape ``(n_free, batch)`` to the residuals, shape
    ``(n_residuals, batch)``; it runs the simulations."""

    def __init__(self, residuals: Callable[[np.ndarray], np.ndarray], free: Sequence[Free], step: float = 0.01) -> None:
        self.residuals = residuals
        self.free = tuple(free)
        self.step = step
        self.cache: dict[bytes, tuple[np.ndarray, np.ndarray]] = {}
        self.plant_runs = 0

    def _both(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        key = theta.tobytes()
        if key not in self.cache:
            steps = [self.step if f.log else self.step * (f.high - f.low) for f in self.free]
            cols = np.column_stack([theta] + [theta + h * e for h, e in zip(steps, np.eye(len(theta)), strict=True)])
            r = self.residuals(cols)
            self.plant_runs += cols.shape[1]
            jac = (r[:, 1:] - r[:, :1]) / np.array(steps)
            self.cache = {key: (r[:, 0], jac)}
            print(f"  |r| = {np.linalg.norm(r[:, 0]):.4f}  max |r_i| = {np.max(np.abs(r[:, 0])):.3f}", flush=True)
        return self.cache[key]

    def fun(self, theta: np.ndarray) -> np.ndarray:
        return self._both(theta)[0]

    def jac(self, theta: np.ndarray) -> np.ndarray:
        return self._both(theta)[1]


def bounds(free: Sequence[Free]) -> tuple[np.ndarray, np.ndarray]:
    """The optimiser's lower and upper bounds of ``free``."""
    return np.array([f.to_x(f.low) for f in free]), np.array([f.to_x(f.high) for f in free])


@dataclass
class Search:
    """Every fit of a search (:func:`fit`) and the best one."""

    best: OptimizeResult
    """The fit of lowest cost; ``best.latency`` and ``best.start_index`` say where it started."""
    fits: list[OptimizeResult]
    plant_runs: int
    """Plants simulated in all (a Jacobian's columns count one each)."""


def fit(
    free: Sequence[Free],
    residuals_at: Callable[[int], Callable[[np.ndarray], np.ndarray]],
    latencies: Sequence[int],
    starts: int,
    max_nfev: int,
    labels: Sequence[str],
) -> Search:
    """Fit ``free`` for every latency of ``latencies``, each from ``starts`` starting points (the
    declared one, then uniform draws inside the (log) bounds from a fixed seed), and keep the lowest
    cost. ``residuals_at(latency)`` is the batched residual function (:class:`BatchedObjective`)
    for that latency; ``labels`` name the residuals in the progress lines (the worst three)."""
    lower, upper = bounds(free)
    declared = np.array([f.to_x(f.start) for f in free])
    draws = np.random.default_rng(0).uniform(lower, upper, size=(starts - 1, len(lower)))
    fits, plant_runs = [], 0
    for latency in latencies:
        objective = BatchedObjective(residuals_at(latency), free)
        for k, start in enumerate([declared, *draws]):
            result = least_squares(
                objective.fun,
                start,
                jac=objective.jac,
                bounds=(lower, upper),
                x_scale="jac",
                method="trf",
                max_nfev=max_nfev,
                ftol=1e-6,
                xtol=1e-6,
                gtol=1e-8,
            )
            result.latency, result.start_index = latency, k
            worst = sorted(zip(result.fun, labels, strict=True), key=lambda r: -abs(r[0]))[:3]
            print(
                f"latency {latency} start {k}: cost {result.cost:.4f}, status {result.status}, nfev {result.nfev}; "
                f"worst {[(n, round(float(r), 2)) for r, n in worst]}",
                flush=True,
            )
            fits.append(result)
        plant_runs += objective.plant_runs
    return Search(best=min(fits, key=lambda f: f.cost), fits=fits, plant_runs=plant_runs)


def fitted_values(free: Sequence[Free], x: np.ndarray) -> dict[str, float]:
    """The fitted values of ``free`` at the optimiser's variables ``x``, by name."""
    return {f.name: float(f.from_x(v)) for f, v in zip(free, x, strict=True)}


def optimizer_status(free: Sequence[Free], search: Search) -> dict[str, Any]:
    """The optimiser's report of ``search``: method, status, message, cost, evaluations, the
    values at their bounds, the latency kept, and every start's cost and status."""
    lower, upper = bounds(free)
    best = search.best
    at_bound = [
        f.name
        for f, x, lo, hi in zip(free, best.x, lower, upper, strict=True)
        if min(x - lo, hi - x) < 1e-6 * (hi - lo)
    ]
    return {
        "method": "scipy.optimize.least_squares trf",
        "status": int(best.status),
        "message": best.message,
        "cost": float(best.cost),
        "nfev": int(best.nfev),
        "njev": int(best.njev or 0),
        "at_bounds": at_bound,
        "latency": best.latency,
        "starts": [
            {
                "latency": f.latency,
                "start": f.start_index,
                "cost": float(f.cost),
                "status": int(f.status),
                "nfev": int(f.nfev),
            }
            for f in search.fits
        ],
    }
