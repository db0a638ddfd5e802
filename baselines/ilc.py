"""Iterative learning control on top of the (shaped) feedforward, from earlier trials of the task.

Before the episode the agent runs ``trials`` open-loop attempts of the task on the same plant
instance (``context.run_open_loop``) and after each one corrects the force it will apply,

    w_{j+1} = w_j + gamma_j d_j,   d_j = argmin |Q e_j - G d|^2 + rho |d / s|^2  over  0 <= w_j + d <= w_max,

where ``w`` is the electrostatic force (N per unit stretch) of the voltage per period (square-root
linearised with :class:`baselines.linear_model.LinearModel`), ``e_j`` the measured error of trial
``j``, ``G`` the zero-order-hold model of Eq. (1) linearised with the paper's parameters (a
convolution over the whole trial), ``Q`` a zero-phase Butterworth low-pass that keeps the learning
away from the 63 Hz resonance, where the model's error is largest, and from the sensor noise, and
``s`` the force that holds the mass 1 m away (so ``rho`` weighs the correction against the error
in metres of static displacement). The bounds are the amplifier's 0-10 kV: where the reference
needs a pull (the bottoms of a fast sine, where the plant's creep pushes the mass up), the
correction is the best one within them, not an unconstrained one clipped afterwards (which spreads
the unreachable error onto its neighbours). The learning gain ``gamma_j = 1 / (1 + j * decay)``
starts at 1 and falls, so later trials average the sensor noise rather than learn it. Trial 0 is the shaped
feedforward (:mod:`baselines.shaped_feedforward`); the target is its reference (for a stair the
smoothed one). A short step experiment first measures the sensor's latency
(:mod:`baselines.latency`), and each trial's reading is realigned by it, so the learning puts the
true displacement, not the late reading, on the reference. The episode itself is then run open
loop with the learned voltages.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from scipy.optimize import minimize

from baselines.base import Agent
from baselines.feedforward import feedforward_voltages
from baselines.latency import LATENCY_FAMILY, estimate_latency, run_aligned
from baselines.linear_model import LinearModel
from baselines.shaped_feedforward import ShapedFeedforward, smoothed_reference
from dea_gym.agents import AgentContext, Knowledge
from dea_gym.physics import model
from dea_gym.tasks import Trajectory

UM = 1e-6


def zero_phase_lowpass(f: np.ndarray, cutoff: float, order: int) -> np.ndarray:
    """Magnitude of a Butterworth low-pass of ``order`` at ``f`` (Hz): applied with zero phase."""
    return 1.0 / np.sqrt(1.0 + (f / cutoff) ** (2 * order))


def bounded_least_squares(
    forward: Callable[[np.ndarray], np.ndarray],
    adjoint: Callable[[np.ndarray], np.ndarray],
    b: np.ndarray,
    low: np.ndarray,
    high: np.ndarray,
    rho: float = 0.0,
    iterations: int = 2000,
) -> np.ndarray:
    """``argmin |A d - b|^2 + rho |d|^2`` over ``low <= d <= high``, given ``A`` as the products
    ``forward(d) = A d`` and ``adjoint(r) = A' r``: L-BFGS-B (one product of each per iteration, so
    long trials need no matrix). Scale ``A`` and ``b`` to order one: the stopping tests are absolute."""

    def cost(d: np.ndarray) -> tuple[float, np.ndarray]:
        r = forward(d) - b
        return float(r @ r + rho * (d @ d)), 2.0 * (adjoint(r) + rho * d)

    bounds = np.column_stack([low, high])
    return minimize(
        cost, np.zeros(len(low)), jac=True, method="L-BFGS-B", bounds=bounds, options={"maxiter": iterations}
    ).x


class ILC(Agent):
    """Norm-optimal ILC within the amplifier's range, with a Q filter (module doc), learned over
    ``trials`` earlier trials.

    Uses: the reference, the paper's identified parameters (``context.model``: the linearised
    model and the shaped feedforward), one step experiment (eight 30 ms steps: the sensor's latency) and
    ``trials`` open-loop attempts of the same task on the same plant instance (measured
    displacement only). The episode is open loop.
    ``stats["trial_e_rms_meas"]`` is the measured e_rms (um) of the last trial; the per-trial history
    is in ``history`` (um).
    """

    name = "ilc"
    summary = (
        "iterative learning control on the shaped feedforward, each trial's correction the least-squares one "
        "within 0–10 kV, from earlier trials of the same task on the same plant"
    )
    feedback = False
    trials = 8
    knowledge = Knowledge(model="paper Eq. (1)", identified=LATENCY_FAMILY, simulator_family=True, preview=True)
    cutoff = 25.0
    """Cut-off of the Q filter, Hz (below the 63 Hz resonance)."""
    order = 4
    """Order of the Q filter."""
    decay = 0.5
    """Learning-gain decay per trial: ``gamma_j = 1 / (1 + j * decay)``."""
    rho = 0.1
    """Weight of the correction's size against the error (module doc)."""

    def reset(self, task: Trajectory, context: AgentContext) -> None:
        self._context = context
        dt, n, p = context.dt, task.steps(context.dt), context.model
        reference = smoothed_reference(
            task, context, ShapedFeedforward.min_transition, ShapedFeedforward.voltage_margin
        )
        volts, _ = feedforward_voltages(reference, dt, n, p)
        target = reference.position((np.arange(n) + 1) * dt)
        lam = model.stretch(target, p)
        linear = LinearModel(p)
        top = linear.force(context.v_max, lam)
        w = linear.force(volts, lam)
        q = zero_phase_lowpass(np.fft.rfftfreq(2 * n, dt), self.cutoff, self.order)
        # G in um of displacement per um of static displacement's force, zero-padded to 2n periods
        # (the response has died out long before n periods, so the circular convolution is G's).
        unit = linear.stiffness_per_m * UM
        response = linear.frequency_response(dt, 2 * n) * linear.stiffness_per_m

        def forward(d: np.ndarray) -> np.ndarray:
            return np.fft.irfft(np.fft.rfft(d, 2 * n) * response, 2 * n)[:n]

        def adjoint(r: np.ndarray) -> np.ndarray:
            return np.fft.irfft(np.fft.rfft(r, 2 * n) * np.conj(response), 2 * n)[:n]

        self.latency = estimate_latency(context)
        self.history: list[float] = []
        for j in range(self.trials):
            e = target - run_aligned(context, linear.voltage(w, lam, context.v_max), self.latency)
            self.history.append(float(np.sqrt(np.mean(e * e))) / UM)
            filtered = np.fft.irfft(np.fft.rfft(np.pad(e, (0, n), mode="reflect")) * q, 2 * n)[:n] / UM
            d = bounded_least_squares(forward, adjoint, filtered, -w / unit, (top - w) / unit, self.rho)
            w = w + d * unit / (1.0 + j * self.decay)
        self._voltages = linear.voltage(w, lam, context.v_max)
        self.stats = {"trial_e_rms_meas": self.history[-1] if self.history else float("nan"), "latency": self.latency}
        self._k = 0

    def act(self, obs: np.ndarray) -> np.ndarray:
        v = self._voltages[min(self._k, len(self._voltages) - 1)]
        self._k += 1
        return np.array([self._context.voltage_to_action(float(v))], dtype=np.float32)
