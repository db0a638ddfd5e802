"""Feedforward that also inverts a viscoelastic model identified on the plant (Zou and Gu, 2019).

Before the episode the agent runs two open-loop identification experiments on its plant instance
(``context.run_open_loop``): a staircase of voltages (the paper model's static voltages of
``IDENTIFICATION_LEVELS``, held for ``IDENTIFICATION_HOLDS``), and fits, to the measured
displacement, the quasi-static force balance of Eq. (1) with Maxwell branches,

    G [mu s(lam) + sum_k mu_k (s(lam) - s(q_k))] = -f(lam) Phi^2,   q_k' = (lam - q_k) / tau_k,

(``s`` the spring shape of :func:`dea_gym.physics.model.spring_shape`, ``f`` the electrostatic factor):
outside the first ``SETTLE`` s after each voltage jump (where inertia matters) the equation is
linear in the moduli ``(mu, mu_1, mu_2)`` once the relaxation times are fixed, and the branch
stretches ``q_k`` follow from the measured ``lam`` alone. So the fit is a non-negative least
squares for the moduli on a grid of relaxation times, with none, one or two branches (a branch is
kept only if it halves the squared residual).

A second experiment, a 6 s sweep of the force about mid-range (1 -> 90 Hz), then gives the mass,
the damping and one fast branch (a few ms to 0.1 s, which the quasi-static fit cannot see) from the
linearised model's dynamic stiffness (:func:`identify_dynamics`).

The squared voltage is then Eq. (2) of the identified model: the paper's feedforward
(:func:`baselines.feedforward.feedforward_voltages`) with the identified equilibrium modulus, mass
and damping, minus the identified branches' force along the desired trajectory (their stretches
integrated along it, exactly as the plant would if it followed), divided by the electrostatic
factor. Stairs get the minimum-time transitions of :mod:`baselines.shaped_feedforward`. The
amplifier's first-order lag, whose bandwidth the step experiment of :mod:`baselines.latency`
fits, is inverted period by period (:func:`baselines.feedforward.lag_inverse`), and taken out of
the sweep's force.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
from scipy.optimize import nnls
from scipy.signal import butter, filtfilt

from baselines.feedforward import Feedforward, lag_inverse
from baselines.latency import LATENCY_FAMILY, StepFit, identify_step, run_aligned
from baselines.shaped_feedforward import ShapedFeedforward, smoothed_reference
from dea_gym.agents import AgentContext, Knowledge
from dea_gym.physics import model
from dea_gym.physics.feedforward import branch_states, visco_voltages
from dea_gym.physics.params import MembraneParams
from dea_gym.tasks import Trajectory

UM = 1e-6
IDENTIFICATION_LEVELS = (60 * UM, 100 * UM, 20 * UM, 80 * UM, 40 * UM, 110 * UM, 10 * UM, 70 * UM)
"""Displacements whose static voltages (paper model) the identification staircase holds, m."""
IDENTIFICATION_HOLDS = (3.0, 1.0, 2.0, 0.5, 1.5, 2.0, 1.0, 2.0)
"""How long each level is held, s (13 s in all: time scales from 0.1 s to ~10 s are excited)."""
SETTLE = 0.3
"""Seconds after each voltage jump left out of the quasi-static fit (the 63 Hz ringing)."""
KEEP_BRANCH = 0.5
"""A further branch is kept only if the fit's squared residual falls below this fraction."""
SMOOTHING = 5.0
"""Cut-off of the zero-phase low-pass applied to the reading before the fit, Hz."""
TAU_GRID = tuple(float(v) for v in np.geomspace(0.1, 30.0, 29))
"""Relaxation times searched, s (ratio 1.23 between neighbours). Branches much faster than
``SETTLE`` leave too little trace in the quasi-static windows to be told apart; they are left to
the damping."""


CHIRP_BAND = (1.0, 90.0)
"""Frequencies swept by the dynamic identification experiment, Hz (the 63 Hz resonance inside)."""
CHIRP_DURATION = 6.0
"""Length of the sweep, s."""
CHIRP_CENTRE = 55 * UM
"""Displacement about which the sweep is made (the middle of the paper's range), m."""
CHIRP_AMPLITUDE = 15 * UM
"""Static displacement amplitude of the swept force, m (several times more at the resonance)."""
FAST_TAU_GRID = tuple(float(v) for v in np.geomspace(2e-3, 0.1, 25))
"""Relaxation times searched for the fast branch, s."""


def identify(context: AgentContext, latency: int = 0) -> tuple[MembraneParams, float]:
    """The paper's model with an equilibrium modulus and up to two Maxwell branches fitted to the
    staircase experiment (module doc); returns ``(parameters, rms residual of the fit in N per unit
    stretch)``."""
    p, dt = context.model, context.dt
    holds = np.round(np.asarray(IDENTIFICATION_HOLDS) / dt).astype(int)
    volts = np.repeat(model.static_voltage(np.asarray(IDENTIFICATION_LEVELS), p), holds)
    reading = run_aligned(context, volts, latency)
    since_jump = np.concatenate([np.arange(h) for h in holds]) * dt
    use = since_jump >= SETTLE
    # The sensor noise would sit in the regressors (and bias the fit): the stretch in the balance is
    # a zero-phase low-pass of the reading within each hold, once its ringing has decayed; the branch
    # stretches, already low-passes of the stretch, integrate the raw reading.
    b, a = butter(2, SMOOTHING * 2.0 * dt)
    smooth = reading.copy()
    quiet = since_jump >= 0.5 * SETTLE  # the ringing has decayed 20-fold: the filter cannot smear it in
    for part in np.split(np.arange(len(volts)), np.cumsum(holds)[:-1]):
        part = part[quiet[part]]
        smooth[part] = filtfilt(b, a, reading[part])
    lam = model.stretch(smooth, p)
    drive = (model.electrostatic_factor(lam, p) * volts * volts)[use]
    shape = model.spring_shape(lam, p)
    raw_states = branch_states(model.stretch(reading, p), TAU_GRID, dt, p.prestretch1)
    relaxation = {tau: shape - model.spring_shape(q, p) for tau, q in zip(TAU_GRID, raw_states, strict=True)}
    # Least squares through the Gram matrix of every column once: for a pair of times,
    # |A m - y|^2 = |L' m - L^-1 A'y|^2 + |y|^2 - |L^-1 A'y|^2 with A'A = L L'.
    columns = -p.G * np.column_stack([shape] + [relaxation[tau] for tau in TAU_GRID])[use]
    scale = np.linalg.norm(columns, axis=0)
    columns = columns / scale
    gram, moment, energy = columns.T @ columns, columns.T @ drive, float(drive @ drive)

    def fit(idx: list[int]) -> tuple[float, np.ndarray]:
        chol = np.linalg.cholesky(gram[np.ix_(idx, idx)])
        projected = np.linalg.solve(chol, moment[idx])
        weights, rest = nnls(chol.T, projected)
        return rest * rest + energy - projected @ projected, weights / scale[idx]

    # The best fit with 0, 1 and 2 branches; a branch is kept only if it cuts the squared residual
    # by ``1 - KEEP_BRANCH`` (fast branches are otherwise fitted to nothing but small misfits).
    chosen = (*fit([0]), ())
    for n_branches in (1, 2):
        trials = [(*fit([0, *pair]), pair) for pair in itertools.combinations(range(1, len(TAU_GRID) + 1), n_branches)]
        best = min(trials, key=lambda trial: trial[0])
        if best[0] < KEEP_BRANCH * chosen[0]:
            chosen = best
    residual_sq, moduli, pair = chosen
    kept = [(float(m), TAU_GRID[i - 1]) for m, i in zip(moduli[1:], pair, strict=True) if m > 0.0]
    fitted = p.replace(mu=float(moduli[0]), visco_mu=tuple(m for m, _ in kept), visco_tau=tuple(t for _, t in kept))
    return fitted, float(np.sqrt(max(residual_sq, 0.0) / np.count_nonzero(use)))


def dynamic_stiffness_columns(omega: np.ndarray, x: np.ndarray, tau: float) -> np.ndarray:
    """Columns of ``D(w) X(w)`` for the unknowns ``(M, c, k_fast)`` of
    ``D = -M w^2 + j w c + k j w tau / (1 + j w tau)``."""
    s = 1j * omega
    return np.column_stack([s * s * x, s * x, s * tau / (1.0 + s * tau) * x])


def identify_dynamics(
    context: AgentContext, static: MembraneParams, latency: int = 0, bandwidth: float = math.inf
) -> MembraneParams:
    """``static`` (the staircase fit) with the mass, the damping and one fast Maxwell branch fitted to
    a force sweep about ``CHIRP_CENTRE``: the dynamic stiffness of the linearised model,

        W(w) = [M (jw)^2 + c jw + k_eq + sum_k k_k jw tau_k / (1 + jw tau_k)] X(w) / L1A,

    with the staircase's ``k_eq`` and slow branches known, is linear in ``(M, c, k_fast)`` for a
    given ``tau_fast``: a non-negative least squares on the swept band (equation error, so bins
    where the sensor noise dominates weigh little), on a grid of ``tau_fast``. The measured
    spectrum is corrected for the zero-order hold (half a period and the hold's sinc), and the
    demanded force for an amplifier with a first-order lag of ``bandwidth`` Hz (the force's
    small-signal part follows the lagged voltage)."""
    p, dt = static, context.dt
    n = round(CHIRP_DURATION / dt)
    t = np.arange(n) * dt
    f0, f1 = CHIRP_BAND
    phase = 2.0 * np.pi * (f0 * t + 0.5 * (f1 - f0) / CHIRP_DURATION * t * t)
    lam0 = model.stretch(CHIRP_CENTRE, p)
    k_eq = float(model.linear_stiffness(p, lam0))
    static_force = -float(model.elastic_force(lam0, p))
    swing = CHIRP_AMPLITUDE / p.L1 * k_eq
    force = static_force + swing * np.sin(phase)
    volts = np.sqrt(np.maximum(force / model.electrostatic_factor(lam0, p), 0.0))
    lam = model.stretch(run_aligned(context, volts, latency), p)
    w_in = model.electrostatic_factor(lam, p) * volts * volts
    freq = np.fft.rfftfreq(n, dt)
    omega = 2.0 * np.pi * freq
    band = (freq >= f0) & (freq <= f1)
    dlam = np.fft.rfft(lam - np.mean(lam))[band]
    om = omega[band]
    w_hat = np.fft.rfft(w_in - np.mean(w_in))[band] / (1.0 + 1j * om / (2.0 * np.pi * bandwidth))
    # The reading ends the period over which the force was held: half a period ahead of it.
    dlam = dlam * np.exp(-0.5j * om * dt) / np.sinc(om * dt / (2.0 * np.pi))
    known = k_eq + sum(
        float(model.linear_stiffness(p.replace(mu=mu_k), lam0)) * 1j * om * tau_k / (1.0 + 1j * om * tau_k)
        for mu_k, tau_k in zip(p.visco_mu, p.visco_tau, strict=True)
    )
    target = w_hat - known * dlam
    best = (np.inf, None)
    for tau in FAST_TAU_GRID:
        cols = dynamic_stiffness_columns(om, dlam, tau)
        a = np.vstack([cols.real, cols.imag])
        b = np.concatenate([target.real, target.imag])
        scale = np.linalg.norm(a, axis=0)
        coef, residual = nnls(a / scale, b)
        if residual < best[0]:
            best = (residual, (coef / scale, tau))
    (mass, damping, k_fast), tau = best[1]
    mu_fast = k_fast / float(model.linear_stiffness(p.replace(mu=1.0), lam0))
    branches = [(m, t) for m, t in ((mu_fast, tau), *zip(p.visco_mu, p.visco_tau, strict=True)) if m > 0.0]
    # A bound of the non-negative fit (no mass or no damping) means the sweep did not determine it
    # (e.g. a latency estimate a period off turns the phase into negative damping): keep the paper's.
    mass = float(mass) if mass > 0.0 else p.M
    damping = float(damping) if damping > 0.0 else p.c
    return p.replace(M=mass, c=damping, visco_mu=tuple(m for m, _ in branches), visco_tau=tuple(t for _, t in branches))


def identified_stats(fitted: MembraneParams, step: StepFit, residual: float, clipped: int) -> dict[str, float]:
    """The ``stats`` of an agent built on :func:`identify_dynamics`: the periods its feedforward
    clips at 0 V, the step experiment's latency and bandwidth, the staircase fit's residual, and the
    identified values (moduli kPa, times s, mass g, damping N s/m)."""
    stats = {
        "clipped": clipped,
        "latency": step.latency,
        "amp_bandwidth_hz": step.bandwidth,
        "fit_residual": residual,
        "mu_kpa": fitted.mu / 1e3,
        "M_g": fitted.M * 1e3,
        "c": fitted.c,
    }
    for i, (mu_k, tau_k) in enumerate(zip(fitted.visco_mu, fitted.visco_tau, strict=True)):
        stats[f"branch{i + 1}_kpa"] = mu_k / 1e3
        stats[f"branch{i + 1}_tau_s"] = tau_k
    return stats


class ViscoFeedforward(Feedforward):
    """Eq. (2) with viscoelastic branches identified on the plant instance (module doc).

    Uses: the reference, the paper's identified parameters (``context.model``: eps, geometry, and
    the starting point of the identification: the staircase's static voltages and the sweep's
    operating point) and three open-loop experiments on the plant (measured displacement only):
    eight 30 ms steps (the sensor's latency, taken out of the other two, and the amplifier's
    bandwidth, :mod:`baselines.latency`), the 13 s staircase (equilibrium modulus, slow branches)
    and a 6 s force sweep (mass, damping, a fast branch). No feedback, no trials. ``stats`` holds the
    identified values (moduli kPa, times s, mass g, damping N s/m) and the staircase fit's rms residual.
    """

    name = "feedforward-visco"
    summary = (
        "feedforward that inverts a viscoelastic model and the amplifier's lag, both identified from "
        "open-loop experiments (Zou and Gu's idea)"
    )
    feedback = False
    knowledge = Knowledge(
        model="identified",
        identified="Eq. (1) with Maxwell branches of the neo-Hookean shape (paper geometry and permittivity), "
        f"mass, damping, first-order amplifier lag, {LATENCY_FAMILY}",
        simulator_family=True,
        preview=True,
    )

    def reset(self, task: Trajectory, context: AgentContext) -> None:
        self._context = context
        step = identify_step(context)
        static, residual = identify(context, step.latency)
        fitted = identify_dynamics(context, static, step.latency, step.bandwidth)
        self.identified = fitted
        reference = smoothed_reference(
            task, context, ShapedFeedforward.min_transition, ShapedFeedforward.voltage_margin
        )
        volts, clipped = visco_voltages(reference, context.dt, task.steps(context.dt), fitted)
        self._voltages = lag_inverse(volts * volts, step.bandwidth, context.dt, context.v_max)
        self.stats = identified_stats(fitted, step, residual, clipped)
        self._k = 0
