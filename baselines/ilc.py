"""Iterative learning control on top of the (shaped) feedforward, from earlier trials of the task.

Before the episode the agent runs ``trials`` open-loop attempts of the task on the same plant
instance (``context.run_open_loop``) and after each one corrects the force it will apply,

    w_{j+1} = clip(w_j + gamma_j Q G^-1 e_j),

where ``w`` is the electrostatic force (N per unit stretch) of the voltage per period (square-root
linearised with :class:`baselines.linear_model.LinearModel`), ``e_j`` the measured error of trial
``j``, ``G`` the zero-order-hold model of Eq. (1) linearised with the paper's parameters (inverted in
the frequency domain, over the whole trial, so non-causally), and ``Q`` a zero-phase Butterworth
low-pass that keeps the learning away from the 63 Hz resonance, where the model's error is largest,
and from the sensor noise. The learning gain ``gamma_j = 1 / (1 + j * decay)`` starts at 1 and
falls, so later trials average the sensor noise rather than learn it. Trial 0 is the shaped
feedforward (:mod:`baselines.shaped_feedforward`); the target is its reference (for a stair the
smoothed one). A short step experiment first measures the sensor's latency
(:mod:`baselines.latency`), and each trial's reading is realigned by it, so the learning puts the
true displacement, not the late reading, on the reference. The episode itself is then run open
loop with the learned voltages.
"""

from __future__ import annotations

import numpy as np

from baselines.base import Agent
from baselines.feedforward import feedforward_voltages
from baselines.latency import estimate_latency, run_aligned
from baselines.linear_model import LinearModel
from baselines.shaped_feedforward import ShapedFeedforward, smoothed_reference
from dea_gym.evaluation import AgentContext
from dea_gym.physics import model
from dea_gym.tasks import Trajectory


def zero_phase_lowpass(f: np.ndarray, cutoff: float, order: int) -> np.ndarray:
    """Magnitude of a Butterworth low-pass of ``order`` at ``f`` (Hz): applied with zero phase."""
    return 1.0 / np.sqrt(1.0 + (f / cutoff) ** (2 * order))


class ILC(Agent):
    """Model-inverse ILC with a Q filter (module doc), learned over ``trials`` earlier trials.

    Uses: the reference, the paper's identified parameters (``context.model``: the linearised
    model and the shaped feedforward), one step experiment (eight 30 ms steps: the sensor's latency) and
    ``trials`` open-loop attempts of the same task on the same plant instance (measured
    displacement only). The episode is open loop.
    ``stats["trial_e_rms_meas"]`` is the measured e_rms (um) of the last trial; the per-trial history
    is in ``history`` (um).
    """

    name = "ilc"
    trials = 8
    cutoff = 25.0
    """Cut-off of the Q filter, Hz (below the 63 Hz resonance)."""
    order = 4
    """Order of the Q filter."""
    decay = 0.5
    """Learning-gain decay per trial: ``gamma_j = 1 / (1 + j * decay)``."""

    def reset(self, task: Trajectory, context: AgentContext) -> None:
        self._context = context
        dt, n, p = context.dt, task.steps(context.dt), context.model
        reference = smoothed_reference(task, context, ShapedFeedforward.min_transition, ShapedFeedforward.voltage_margin)
        volts, _ = feedforward_voltages(reference, dt, n, p)
        target = reference.position((np.arange(n) + 1) * dt)
        lam = model.stretch(target, p)
        linear = LinearModel(p)
        top = linear.force(context.v_max, lam)
        learn = self.learning_filter(linear, dt, 2 * n)
        w = linear.force(volts, lam)
        self.latency = estimate_latency(context)
        self.history: list[float] = []
        for j in range(self.trials):
            e = target - run_aligned(context, linear.voltage(w, lam, context.v_max), self.latency)
            self.history.append(float(np.sqrt(np.mean(e * e))) / 1e-6)
            padded = np.pad(e, (0, n), mode="reflect")
            correction = np.fft.irfft(np.fft.rfft(padded) * learn, 2 * n)[:n]
            w = np.clip(w + correction / (1.0 + j * self.decay), 0.0, top)
        self._voltages = linear.voltage(w, lam, context.v_max)
        self.stats = {"trial_e_rms_meas": self.history[-1] if self.history else float("nan"), "latency": self.latency}
        self._k = 0

    def learning_filter(self, linear: LinearModel, dt: float, n: int) -> np.ndarray:
        """``Q / G`` on the ``n``-point rFFT grid (N per unit stretch per m)."""
        f = np.fft.rfftfreq(n, dt)
        return zero_phase_lowpass(f, self.cutoff, self.order) / linear.frequency_response(dt, n)

    def act(self, obs: np.ndarray) -> np.ndarray:
        v = self._voltages[min(self._k, len(self._voltages) - 1)]
        self._k += 1
        return np.array([self._context.voltage_to_action(float(v))], dtype=np.float32)
