"""Offset-free model predictive control on the linearised identified model, around the feedforward.

The nominal input is the shaped feedforward (:mod:`baselines.shaped_feedforward`: Eq. (2) of the
reference, stairs with minimum-time transitions), which makes the paper's model follow the
(smoothed) reference exactly. The MPC controls the deviation from it with the zero-order-hold
model of Eq. (1) linearised with the paper's parameters (:class:`baselines.linear_model.LinearModel`,
input: electrostatic force ``w``, N per unit stretch), augmented with a constant input disturbance
``d`` that carries everything the model leaves out (creep, parameter error), so the loop has no
steady-state offset. A steady-state Kalman filter estimates ``(dx, dx', d)`` (and the lagged
force, below) from the sensor; its measurement noise is the standard deviation of the sensor
measured in a 0.2 s experiment at 0 V before the episode (floored at ``noise_floor``). The
sensor's latency, measured by a step experiment (eight 30 ms steps, :mod:`baselines.latency`), is
handled by correcting the estimate of the state that many periods ago and carrying it to the
present with the forces applied since. The same experiment fits the amplifier's first-order lag:
the feedforward is inverted through it (:func:`baselines.feedforward.lag_inverse`) and the model
carries it as a third state (the lagged force), so the loop is not unstable where the amplifier
delays its forces.

Every period it minimises over the next ``horizon`` forces ``z_i = dw_i + d``

    sum_i  dx_i^2 + rho (L1A / k)^2 z_i^2

subject to the amplifier's range ``0 <= Phi_i <= v_max`` (a box on each ``dw_i``, since
``w_nom + dw`` is the force of ``Phi^2``): a condensed box-constrained QP solved by projected
gradient descent from the unconstrained optimum (exact when no bound is active), and applies the
first force.
"""

from __future__ import annotations

from collections import deque

import numpy as np
from scipy.linalg import solve_discrete_are

from baselines.base import Agent
from baselines.feedforward import feedforward_voltages, lag_inverse
from baselines.latency import LATENCY_FAMILY, identify_step
from baselines.linear_model import LinearModel
from baselines.observation import measured_displacement
from baselines.shaped_feedforward import ShapedFeedforward, smoothed_reference
from dea_gym.agents import AgentContext, Knowledge
from dea_gym.physics import model
from dea_gym.tasks import Trajectory

NOISE_EXPERIMENT = 0.2
"""Length of the 0 V experiment that measures the sensor noise, s."""


def box_qp(h: np.ndarray, g: np.ndarray, lo: np.ndarray, hi: np.ndarray, iterations: int) -> np.ndarray:
    """``argmin 0.5 z'Hz + g'z`` over ``lo <= z <= hi`` by projected gradient from the clipped
    unconstrained optimum (``H`` symmetric positive definite)."""
    z = np.linalg.solve(h, -g)
    if ((z >= lo) & (z <= hi)).all():  # the array methods: np.all and np.clip's numbers, without their wrappers
        return z
    step = 1.0 / np.linalg.eigvalsh(h)[-1]
    z = z.clip(lo, hi)
    for _ in range(iterations):
        z = (z - step * (h @ z + g)).clip(lo, hi)
    return z


class MPC(Agent):
    """Offset-free linear MPC with the 0-10 kV limit as a constraint (module doc).

    Uses: the reference, the paper's identified parameters (``context.model``), the sensor's
    readings, and two short open-loop experiments (``context.run_open_loop``): 0.2 s at 0 V (the
    sensor's noise) and eight 30 ms steps (its latency and amplifier lag). No trials.
    ``stats["constrained"]`` counts the periods in which a bound was active.
    """

    name = "mpc"
    summary = "MPC on the linearised paper model with a disturbance observer, 0–10 kV as a box constraint"
    feedback = True
    knowledge = Knowledge(
        model="paper Eq. (1)",
        identified=f"{LATENCY_FAMILY}, first-order amplifier lag, white sensor noise",
        simulator_family=True,
        preview=True,
    )
    horizon = 20
    """Prediction horizon, periods (20 ms: more than one period of the 63 Hz mode)."""
    rho = 0.02
    """Weight of the input relative to the tracking error (both in metres of static displacement)."""
    disturbance_rate = 2e-5
    """Random-walk intensity of the disturbance, in metres of static displacement per sqrt(s)."""
    noise_floor = 0.1e-6
    """Smallest sensor noise assumed by the Kalman filter, m."""
    iterations = 30
    """Projected-gradient iterations when a bound is active."""

    def reset(self, task: Trajectory, context: AgentContext) -> None:
        self._context = context
        dt, n, p = context.dt, task.steps(context.dt), context.model
        linear = LinearModel(p)
        reference = smoothed_reference(
            task, context, ShapedFeedforward.min_transition, ShapedFeedforward.voltage_margin
        )
        volts, clipped = feedforward_voltages(reference, dt, n, p)
        step = identify_step(context)
        volts = lag_inverse(volts * volts, step.bandwidth, dt, context.v_max)
        self._nominal_x = reference.position(np.arange(n + self.horizon) * dt)
        self._lam = model.stretch(self._nominal_x, p)
        w_nom = np.concatenate(
            [linear.force(volts, self._lam[:n]), np.full(self.horizon, linear.force(volts[-1], self._lam[n - 1]))]
        )
        self._w_nom = w_nom
        self._top = linear.force(context.v_max, self._lam)
        self._linear = linear

        ad, bd = linear.discrete(dt, step.bandwidth)
        m = self._order = len(ad)
        scale = linear.stiffness_per_m
        # Augmented model of (dx, dx', lagged force, d): the disturbance adds to the force and stays constant.
        a = np.zeros((m + 1, m + 1))
        a[:m, :m], a[:m, m:] = ad, bd
        a[m, m] = 1.0
        c = np.eye(1, m + 1)
        self._a, self._b = a, np.vstack([bd, [[0.0]]])
        noise = np.std(context.run_open_loop(np.zeros(round(NOISE_EXPERIMENT / dt))).x)
        r = max(float(noise), self.noise_floor) ** 2
        q = np.diag([1e-18] * m + [(scale * self.disturbance_rate) ** 2 * dt])
        cov = solve_discrete_are(a.T, c.T, q, np.array([[r]]))
        self._kalman = (cov @ c.T / (c @ cov @ c.T + r)).ravel()

        # Condensed prediction of dx over the horizon: dx = Phi s0 + Gamma z.
        powers = [np.linalg.matrix_power(ad, i) for i in range(self.horizon + 1)]
        phi = np.array([powers[i + 1][0] for i in range(self.horizon)])
        gamma = np.array(
            [[(powers[i - j] @ bd)[0, 0] if j <= i else 0.0 for j in range(self.horizon)] for i in range(self.horizon)]
        )
        self._phi, self._gamma = phi, gamma
        self._h = gamma.T @ gamma + self.rho * np.eye(self.horizon) / scale**2
        self.latency = step.latency
        self._state = np.zeros(m + 1)
        self._pending: deque[float] = deque([0.0] * self.latency)
        self._k = 0
        self.stats = {
            "clipped": clipped,
            "constrained": 0,
            "sensor_noise_um": float(noise) / 1e-6,
            "latency": self.latency,
            "amp_bandwidth_hz": step.bandwidth,
        }

    def act(self, obs: np.ndarray) -> np.ndarray:
        k = min(self._k, len(self._nominal_x) - self.horizon - 1)
        self._k += 1
        y = measured_displacement(obs)
        # The reading is the displacement ``latency`` periods ago: the Kalman filter corrects the
        # estimate of that past state, which the forces applied since then carry to the present.
        past = max(k - self.latency, 0)
        s = self._state + self._kalman * ((y - self._nominal_x[past]) - self._state[0])
        now = s
        for dw_past in self._pending:
            now = self._a @ now + self._b.ravel() * dw_past
        d = now[self._order]
        window = slice(k, k + self.horizon)
        lo = -self._w_nom[window] + d
        hi = self._top[window] - self._w_nom[window] + d
        g = self._gamma.T @ (self._phi @ now[: self._order])
        z = box_qp(self._h, g, lo, hi, self.iterations)
        if not ((z > lo) & (z < hi)).all():
            self.stats["constrained"] += 1
        dw = z[0] - d
        self._pending.append(dw)
        self._state = self._a @ s + self._b.ravel() * self._pending.popleft()
        w = self._w_nom[k] + dw
        voltage = float(self._linear.voltage(w, self._lam[k], self._context.v_max))
        return np.array([self._context.voltage_to_action(voltage)], dtype=np.float32)
