"""Nonlinear MPC on the viscoelastic model the agent identifies, by real-time iteration with CasADi.

Before the episode the agent identifies its plant exactly as ``feedforward-visco`` does
(:mod:`baselines.visco_feedforward`: the step experiment for the sensor's latency and the
amplifier's bandwidth, the staircase for the equilibrium modulus and slow Maxwell branches, the
sweep for the mass, the damping and a fast branch), and runs 0.2 s at 0 V, whose readings give the
sensor's zero (subtracted from every reading) and its noise. The prediction model is then Eq. (1)
with those branches, written on CasADi symbols by calling :func:`dea_gym.physics.model.derivatives`
itself, driven by the squared voltage ``w`` through the first-order amplifier lag (taken on ``w``:
over each RK4 substep the force is that of ``w``'s exact mean there, held), plus an unknown force
``d`` (N per unit stretch) that carries what the identified model leaves out. Its state is
``z = (lam, lam', q_1 .. q_n, w_amp, d)``; the decision variables are the squared voltages demanded
over the horizon, so the amplifier's range ``0 <= Phi <= v_max`` is a box.

Every period one CasADi function, generated at reset, does the whole numerical work:

- the observer, a constant-gain extended Kalman filter on the delayed state: the reading is the
  displacement ``latency`` periods ago, so the estimate of that past state is predicted one period
  by the nonlinear model and corrected with the gain of the model linearised at mid-range
  (steady-state Kalman gain; ``d`` a random walk, the sensor's measured white noise), then carried
  to the present by the model with the squared voltages applied since (as :mod:`baselines.mpc`);
- the prediction of the displacement over the next ``horizon`` periods from the present estimate,
  ``d`` held, for the warm-start inputs, and its Jacobian with respect to them (CasADi's AD).

Around them one Gauss-Newton step of

    sum_i (x_i - r_i)^2 + rho sum_i (g (w_i - w_ff_i))^2,      0 <= w_i <= v_max^2,

(``r`` the reference, read ahead; ``w_ff`` the squared voltages of the identified model's inverse,
``feedforward-visco``'s, so the model's own optimum is the feedforward and the feedback acts on
what the observer sees; ``g`` the static displacement per squared volt) is a condensed,
box-constrained QP in the ``horizon`` (20) inputs, solved by :func:`baselines.mpc.box_qp`: a
real-time iteration, warm-started from the previous solution shifted by one period (the
feedforward's at the end), which applies the first input. The model takes one RK4 step per 1 ms
period (its error on the 63 Hz mode is about 0.05 % of the motion). Stairs are tracked through
``feedforward-shaped``'s minimum-time transitions.

At a 20-period horizon the function is some 100 000 operations. It is built once per structure
(number of branches, sensor latency) and process, with the fitted values as an input, and compiled
to C once per machine (:mod:`baselines.codegen`; CasADi's virtual machine, with the same numbers,
where there is no C compiler); it is evaluated in place on numpy buffers (no conversion per call).
What a period costs on the machine that ran the benchmark is in the leaderboard's compute section.
"""

from __future__ import annotations

import functools
import math

import numpy as np
from scipy.linalg import solve_discrete_are

from baselines.base import Agent
from baselines.codegen import compiled
from baselines.feedforward import lag_inverse
from baselines.latency import LATENCY_FAMILY, identify_step
from baselines.mpc import NOISE_EXPERIMENT, box_qp
from baselines.observation import measured_displacement
from baselines.shaped_feedforward import ShapedFeedforward, smoothed_reference
from baselines.visco_feedforward import identified_stats, identify, identify_dynamics
from dea_gym.agents import AgentContext, Knowledge
from dea_gym.physics import model
from dea_gym.physics.feedforward import visco_voltages
from dea_gym.physics.params import MembraneParams, replace_unchecked
from dea_gym.tasks import Trajectory

try:
    import casadi
except ImportError:
    casadi = None

INSTALL_HINT = 'the nmpc agent needs CasADi: pip install "dea-gym[nmpc]"'


def substep_decays(bandwidth: float, dt: float, substeps: int) -> tuple[np.ndarray, float]:
    """The mean, over each of ``substeps`` equal parts of a period ``dt``, of the part of the
    amplifier's initial gap to the demand that a first-order lag of ``bandwidth`` Hz leaves
    (``exp(-t / tau)``), and what is left at the period's end."""
    if math.isinf(bandwidth):
        return np.zeros(substeps), 0.0
    tau, h = 1.0 / (2.0 * math.pi * bandwidth), dt / substeps
    starts = np.exp(-np.arange(substeps) * h / tau)
    return starts * tau * (1.0 - math.exp(-h / tau)) / h, math.exp(-dt / tau)


def rates(state: tuple, w, d, p: MembraneParams) -> tuple:
    """Eq. (1) with the Maxwell branches (:func:`model.derivatives`) driven by the squared voltage
    ``w`` (V^2) and an extra force ``d`` (N per unit stretch); numbers or CasADi symbols."""
    out = model.derivatives(state, 0.0, p)
    push = (model.electrostatic_factor(state[0], p) * w + d) / p.M
    return (out[0], out[1] + push, *out[2:])


def rk4(state: tuple, w, d, p: MembraneParams, h: float) -> tuple:
    """``state`` after one classical Runge-Kutta step of length ``h`` with ``w`` and ``d`` held."""
    k1 = rates(state, w, d, p)
    k2 = rates(tuple(s + 0.5 * h * k for s, k in zip(state, k1, strict=True)), w, d, p)
    k3 = rates(tuple(s + 0.5 * h * k for s, k in zip(state, k2, strict=True)), w, d, p)
    k4 = rates(tuple(s + h * k for s, k in zip(state, k3, strict=True)), w, d, p)
    return tuple(s + h / 6.0 * (a + 2.0 * b + 2.0 * c + e) for s, a, b, c, e in zip(state, k1, k2, k3, k4, strict=True))


def period_step(z, w, p: MembraneParams, dt: float, means, end):
    """The model's state ``z = (lam, lam', q_1 .. q_n, w_amp, d)`` (a CasADi column) one control
    period later, the squared voltage ``w`` demanded over it (module doc), the amplifier's lag
    given by ``means`` and ``end`` of :func:`substep_decays` (numbers or symbols)."""
    n = 2 + p.n_branches
    state = tuple(z[i] for i in range(n))
    w_amp, d = z[n], z[n + 1]
    for mean in means:
        state = rk4(state, w + (w_amp - w) * mean, d, p, dt / len(means))
    return casadi.vertcat(*state, w + (w_amp - w) * end, d)


def period_function(p: MembraneParams, dt: float, bandwidth: float, substeps: int) -> casadi.Function:
    """:func:`period_step` as a CasADi function ``(z, w) -> z_next``."""
    z, w = casadi.SX.sym("z", p.n_branches + 4), casadi.SX.sym("w")
    means, end = substep_decays(bandwidth, dt, substeps)
    return casadi.Function("period", [z, w], [period_step(z, w, p, dt, [float(m) for m in means], end)])


def rest_state(p: MembraneParams, x: float = 0.0, w: float = 0.0) -> np.ndarray:
    """``z`` at rest at displacement ``x`` (branches relaxed) under the squared voltage ``w``, no disturbance."""
    lam = float(model.stretch(x, p))
    return np.array([lam, 0.0, *([lam] * p.n_branches), w, 0.0])


def kalman_gain(period: casadi.Function, p: MembraneParams, x: float, process: float, noise: float) -> np.ndarray:
    """Steady-state Kalman gain of ``period`` linearised at rest at ``x`` (under the voltage holding
    it there), for a random-walk disturbance of variance ``process`` per period (the model's other
    states are driven by nothing else) and white sensor noise of variance ``noise`` (m^2). The
    Riccati equation is solved on the states scaled to their sizes (stretches 1e-3, the rate
    0.1 /s, the squared voltage its own, the force 1 N per unit stretch)."""
    w = float(model.static_voltage(x, p)) ** 2
    z, s = casadi.SX.sym("z", p.n_branches + 4), casadi.SX.sym("w")
    linearised = casadi.Function("linearised", [z, s], [casadi.jacobian(period(z, s), z)])
    scale = np.array([1e-3, 0.1, *([1e-3] * p.n_branches), w, 1.0])
    a = np.array(linearised(rest_state(p, x, w), w)) * scale[None, :] / scale[:, None]
    c = np.zeros((1, len(a)))
    c[0, 0] = p.L1 * scale[0]
    q = np.diag([0.0] * (len(a) - 1) + [process])
    cov = solve_discrete_are(a.T, c.T, q, np.array([[noise]]))
    return (cov @ c.T / (c @ cov @ c.T + noise)).ravel() * scale


def theta_layout(n_branches: int, substeps: int) -> dict[str, slice]:
    """Where each part of :func:`control_parameters` lies in ``theta``, in its order: ``mu``, ``M``,
    ``c``, the branches' moduli and times, the amplifier's mean decays over the substeps and its
    decay over the period, the Kalman gain (one entry per state) and the input weight."""
    sizes = {"mu": 1, "M": 1, "c": 1, "visco_mu": n_branches, "visco_tau": n_branches, "means": substeps,
             "end": 1, "gain": n_branches + 4, "weight": 1}  # fmt: skip
    ends = np.cumsum(list(sizes.values()))
    return {name: slice(int(end - size), int(end)) for (name, size), end in zip(sizes.items(), ends, strict=True)}


def control_parameters(
    p: MembraneParams, dt: float, bandwidth: float, substeps: int, gain: np.ndarray, weight: float
) -> np.ndarray:
    """The last input of :func:`control_function`, laid out as :func:`theta_layout` says: what the
    identification fits (``mu``, ``M``, ``c``, the branches' moduli and times), the amplifier's lag
    over a period (:func:`substep_decays`), the Kalman gain and the input weight."""
    means, end = substep_decays(bandwidth, dt, substeps)
    parts = {"mu": [p.mu], "M": [p.M], "c": [p.c], "visco_mu": p.visco_mu, "visco_tau": p.visco_tau,
             "means": means, "end": [end], "gain": gain, "weight": [weight]}  # fmt: skip
    return np.concatenate([parts[name] for name in theta_layout(p.n_branches, substeps)])


@functools.lru_cache(maxsize=32)
def control_function(
    geometry: MembraneParams, dt: float, substeps: int, latency: int, horizon: int, compile: bool = True
) -> casadi.Function:
    """The period's numerical work as one CasADi function (module doc), one per structure and
    process: ``geometry`` gives the membrane's geometry, permittivity and number of branches (its
    fitted values are inputs); with ``compile``, compiled to C where it can be
    (:func:`baselines.codegen.compiled`: the same numbers)

        (z_past, applied, y, w_guess, r, w_ff, theta) -> (z_corrected, H, g),

    ``z_past`` the corrected estimate of the state ``latency + 1`` periods ago, ``applied`` the last
    ``latency + 1`` squared voltages (oldest first), ``y`` the reading (m, the sensor's zero taken
    out), ``w_guess`` the squared voltages of the next ``horizon`` periods about which the
    prediction of the displacement at the end of each is linearised, ``r`` the reference there,
    ``w_ff`` the feedforward's squared voltages and ``theta`` the :func:`control_parameters`; ``H``
    and ``g`` are the Hessian and gradient of the Gauss-Newton QP in the step from ``w_guess``."""
    n = geometry.n_branches
    nz = n + 4
    layout = theta_layout(n, substeps)
    theta = casadi.SX.sym("theta", layout["weight"].stop)
    values = casadi.vertsplit(theta)
    (mu,), (mass,), (damping,) = (values[layout[name]] for name in ("mu", "M", "c"))
    p = replace_unchecked(
        geometry, mu=mu, M=mass, c=damping, visco_mu=tuple(values[layout["visco_mu"]]),
        visco_tau=tuple(values[layout["visco_tau"]]),
    )  # fmt: skip
    means, (end,), (weight,) = values[layout["means"]], values[layout["end"]], values[layout["weight"]]
    gain = theta[layout["gain"]]

    def period(z, w):
        return period_step(z, w, p, dt, means, end)

    z_past, applied = casadi.SX.sym("z_past", nz), casadi.SX.sym("applied", latency + 1)
    y, w_guess = casadi.SX.sym("y"), casadi.SX.sym("w_guess", horizon)
    r, w_ff = casadi.SX.sym("r", horizon), casadi.SX.sym("w_ff", horizon)
    z = period(z_past, applied[0])
    z = z + gain * (y - model.displacement(z[0], p))
    corrected = z
    for i in range(1, latency + 1):
        z = period(z, applied[i])
    x_pred = []
    for i in range(horizon):
        z = period(z, w_guess[i])
        x_pred.append(model.displacement(z[0], p))
    x_pred = casadi.vertcat(*x_pred)
    jac = casadi.jacobian(x_pred, w_guess)
    hessian = casadi.densify(casadi.mtimes(jac.T, jac) + weight * casadi.SX.eye(horizon))
    gradient = casadi.mtimes(jac.T, x_pred - r) + weight * (w_guess - w_ff)
    function = casadi.Function(
        f"dea_gym_nmpc_b{n}_l{latency}_h{horizon}",
        [z_past, applied, y, w_guess, r, w_ff, theta],
        [corrected, hessian, gradient],
    )
    return compiled(function) if compile else function


class Buffers:
    """A CasADi function evaluated in place on numpy arrays (no conversion per call): ``args`` and
    ``results`` are its inputs and outputs, dense, one array each (matrices in column-major order)."""

    def __init__(self, function: casadi.Function) -> None:
        self.args = [np.zeros(function.nnz_in(i)) for i in range(function.n_in())]
        self.results = [np.zeros(function.nnz_out(i)) for i in range(function.n_out())]
        self._buffer, self._evaluate = function.buffer()
        for i, a in enumerate(self.args):
            self._buffer.set_arg(i, memoryview(a))
        for i, a in enumerate(self.results):
            self._buffer.set_res(i, memoryview(a))

    def __call__(self) -> None:
        self._evaluate()


class NMPC(Agent):
    """Nonlinear MPC on the identified viscoelastic model, one Gauss-Newton QP per period (module doc).

    Uses: the reference (all of it, read ahead over the horizon), the paper's parameters as the
    identification's starting point (``context.model``), the sensor's readings, and the open-loop
    experiments of ``feedforward-visco`` plus 0.2 s at 0 V (the sensor's zero and noise). No trials.

    Real time: the benchmark times every agent's ``act``, here each period's whole work (observer,
    prediction, Jacobian and QP; the compiled CasADi function and numpy, one core): the
    leaderboard's *act ms* columns. That is not hard real time: in Python on a shared, non-real-time
    OS a few periods per episode take far longer than the mean (the worst period). On the rig the
    same C would run on a real-time target, where a fixed operation count and a bounded number of
    QP iterations give a bounded time. ``stats`` also holds the identified values (as ``feedforward-visco``'s), the
    sensor's zero and noise, and ``constrained``, the periods in which a bound was active.
    """

    name = "nmpc"
    summary = (
        "nonlinear MPC by real-time iteration (one Gauss–Newton QP per period, CasADi's AD compiled to C, 20-period "
        "horizon, 0–10 kV as a box) on the model `feedforward-visco` identifies, with a constant-gain EKF and"
        " a disturbance force; its time per period is the leaderboard's *act ms*"
    )
    feedback = True
    knowledge = Knowledge(
        model="identified",
        identified="Eq. (1) with Maxwell branches of the neo-Hookean shape (paper geometry and permittivity), "
        f"mass, damping, first-order amplifier lag, {LATENCY_FAMILY}, sensor zero and white noise",
        simulator_family=True,
        preview=True,
    )
    horizon = 20
    """Prediction horizon, periods (20 ms: more than one period of the 63 Hz mode)."""
    substeps = 1
    """RK4 steps per control period in the prediction model."""
    rho = 0.02
    """Weight of the input's deviation from the feedforward relative to the tracking error (both in
    metres of static displacement)."""
    disturbance_rate = 2e-6
    """Random-walk intensity of the disturbance force, in metres of static displacement per sqrt(s): a
    tenth of ``mpc``'s, since the identified model leaves far less out than the paper's."""
    noise_floor = 0.1e-6
    """Smallest sensor noise assumed by the Kalman filter, m."""
    iterations = 30
    """Projected-gradient iterations of the QP when a bound is active."""

    def __init__(self) -> None:
        if casadi is None:
            raise ImportError(INSTALL_HINT)
        super().__init__()

    def reset(self, task: Trajectory, context: AgentContext) -> None:
        self._context = context
        dt, n = context.dt, task.steps(context.dt)
        step = identify_step(context)
        static, residual = identify(context, step.latency)
        fitted = identify_dynamics(context, static, step.latency, step.bandwidth)
        rest = context.run_open_loop(np.zeros(round(NOISE_EXPERIMENT / dt))).x
        self._zero, noise = float(np.mean(rest)), float(np.std(rest))

        reference = smoothed_reference(
            task, context, ShapedFeedforward.min_transition, ShapedFeedforward.voltage_margin
        )
        volts, clipped = visco_voltages(reference, dt, n, fitted)
        demand = lag_inverse(volts * volts, step.bandwidth, dt, context.v_max)
        self._w_ff = np.concatenate([demand * demand, np.full(self.horizon + 1, demand[-1] ** 2)])
        self._reference = reference.position(np.arange(1, n + self.horizon + 1) * dt)

        mid = 0.5 * float(np.max(self._reference))
        lam_mid = float(model.stretch(mid, fitted))
        stiffness = float(model.linear_stiffness(fitted, lam_mid))
        static_gain = float(model.electrostatic_factor(lam_mid, fitted)) / stiffness * fitted.L1
        process = (stiffness / fitted.L1 * self.disturbance_rate) ** 2 * dt
        period = period_function(fitted, dt, step.bandwidth, self.substeps)
        kalman = kalman_gain(period, fitted, mid, process, max(noise, self.noise_floor) ** 2)
        weight = self.rho * static_gain**2
        geometry = fitted.replace(
            mu=1.0, M=1.0, c=1.0, visco_mu=(1.0,) * fitted.n_branches, visco_tau=(1.0,) * fitted.n_branches
        )
        self._work = Buffers(control_function(geometry, dt, self.substeps, step.latency, self.horizon))
        self._z_past, self._applied, self._y, self._guess, self._r, self._w_ff_window, theta = self._work.args
        theta[:] = control_parameters(fitted, dt, step.bandwidth, self.substeps, kalman, weight)
        self._z_past[:] = rest_state(fitted)
        self._guess[:] = self._w_ff[: self.horizon]
        self._n = n
        self._top = context.v_max**2
        self._k = 0
        self.stats = identified_stats(fitted, step, residual, clipped) | {
            "constrained": 0,
            "sensor_noise_um": noise / 1e-6,
            "sensor_zero_um": self._zero / 1e-6,
        }

    def act(self, obs: np.ndarray) -> np.ndarray:
        k, horizon = min(self._k, self._n), self.horizon
        self._k += 1
        self._y[0] = measured_displacement(obs) - self._zero
        self._r[:] = self._reference[k : k + horizon]
        self._w_ff_window[:] = self._w_ff[k : k + horizon]
        self._work()
        corrected, hessian, gradient = self._work.results
        self._z_past[:] = corrected
        lo, hi = -self._guess, self._top - self._guess
        step = box_qp(hessian.reshape(horizon, horizon), gradient, lo, hi, self.iterations)
        if not ((step > lo) & (step < hi)).all():
            self.stats["constrained"] += 1
        w = (self._guess + step).clip(0.0, self._top)
        self._applied[:-1] = self._applied[1:]
        self._applied[-1] = w[0]
        self._guess[:-1] = w[1:]
        self._guess[-1] = self._w_ff[k + horizon]
        return np.array([self._context.voltage_to_action(math.sqrt(w[0]))], dtype=np.float32)
