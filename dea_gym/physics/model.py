"""Eq. (1) of Gu et al. (APL 2015) and what follows from it, as pure functions.

Every function takes Python floats or numpy arrays that broadcast together, so one plant, a batch
of plants and the feedforward inverse share this code; those marked ``@jitable`` are also compiled
into the integrator's kernels when numba is installed (:mod:`dea_gym.physics.jit`). Everything is
SI; forces are those of Eq. (1), i.e. the force balance on the mass divided by L1A (N per unit
stretch).

The state of the membrane is the stretch ``lam`` of Part A (Part B has ``2 * prestretch1 - lam``,
since the frames are fixed), its rate, and one internal stretch ``q_k`` per viscoelastic branch.
"""

from __future__ import annotations

import math
from enum import IntEnum

import numpy as np

from dea_gym.physics.jit import ENABLED, isfinite, jitable, overload, replaced, select
from dea_gym.physics.params import MembraneParams


def stretch(x, p: MembraneParams):
    """Stretch of Part A for a displacement ``x`` (m) of the mass."""
    return p.prestretch1 + x / p.L1


@jitable
def displacement(lam, p: MembraneParams):
    """Displacement of the mass (m) for a stretch ``lam`` of Part A."""
    return p.L1 * (lam - p.prestretch1)


def gent(p: MembraneParams) -> bool:
    """Whether the Gent factor is on. The compiled kernels take neo-Hookean membranes only (a Gent
    one runs in Python), so there this is the constant ``False``: no branch is left in their loops."""
    return p.gent


if ENABLED:

    @overload(gent)
    def _gent_compiled(p):
        return lambda p: False


@jitable
def nominal_stress(lam1, p: MembraneParams):
    """Nominal stress along direction 1 of a membrane held at width stretch ``prestretch2``,
    divided by its shear modulus: ``lam1 - lam1^-3 lam2p^-2`` (neo-Hookean, as in the paper),
    times the Gent factor ``J_m / (J_m - (I1 - 3))`` when ``gent_jm`` is finite."""
    lam2 = p.prestretch2
    inv = 1.0 / (lam1 * lam2)
    s = lam1 - lam1 * inv * inv * inv * inv * lam2 * lam2
    if not gent(p):
        return s
    i1 = lam1 * lam1 + lam2 * lam2 + inv * inv
    return s * p.gent_jm / (p.gent_jm - (i1 - 3.0))


@jitable
def spring_shape(lam, p: MembraneParams):
    """``s(lam_B) - s(lam_A)``: the shape of the net elastic force on the mass (dimensionless).

    For the neo-Hookean energy this is the bracket of Eq. (1),
    ``2 lam1p - 2 lam - (2 lam1p - lam)^-3 lam2p^-2 + lam^-3 lam2p^-2``.
    """
    return nominal_stress(2.0 * p.prestretch1 - lam, p) - nominal_stress(lam, p)


def elastic_force(lam, p: MembraneParams):
    """Net elastic force of the equilibrium springs of Part A and Part B (positive increases lam)."""
    return p.G * p.mu * spring_shape(lam, p)


@jitable
def branch_force(shape, q, mu_k, p: MembraneParams):
    """Force of one Maxwell branch of modulus ``mu_k`` whose relaxed stretch is ``q``, at a stretch
    whose :func:`spring_shape` is ``shape`` (computed once per stretch, shared by all branches).

    The branch spring has the shape of the equilibrium spring and carries no force when ``q == lam``;
    it acts in Part A and Part B alike (their stretches are tied by the fixed frames, so one internal
    stretch per branch describes both).
    """
    return p.G * mu_k * (shape - spring_shape(q, p))


@jitable
def electrostatic_factor(lam, p: MembraneParams):
    """Force per squared volt of the Maxwell stress on Part A, ``G eps lam lam2p^2 / H^2`` (N/V^2)."""
    return p.G * p.eps * lam * p.prestretch2 * p.prestretch2 / (p.H * p.H)


@jitable
def electric_field(voltage, lam, p: MembraneParams):
    """True electric field in Part A, ``voltage * lam * lam2p / H`` (V/m)."""
    return voltage * lam * p.prestretch2 / p.H


@jitable
def part_b_tension(lam, p: MembraneParams):
    """Nominal stress (over mu) of Part B; it goes slack (loss of tension) where this is <= 0."""
    return nominal_stress(2.0 * p.prestretch1 - lam, p)


class FailureCode(IntEnum):
    """What :func:`failure_code` finds (``info["failure"]`` of the env): the physical failures that
    end an episode, numbered from 1, and ``NONE``."""

    NONE = 0
    BREAKDOWN = 1
    """The true field in Part A above the breakdown field."""
    LOSS_OF_TENSION = 2
    """Part B slack, or Part A's stretch at or below 0."""
    NUMERICAL = 3
    """A non-finite state: the step is discarded."""


FAILURES = tuple(code.name.lower() for code in FailureCode if code)
"""The failures' names in the order of their numbers: ``("breakdown", "loss_of_tension", "numerical")``."""


@jitable
def failure_code(lam, lam_dot, voltage, p: MembraneParams, breakdown_field):
    """Which :class:`FailureCode` the membrane is in at stretch ``lam``, rate ``lam_dot`` and
    ``voltage``: a non-finite state before Part B slack or the stretch of Part A at or below 0,
    before a true field in Part A above ``breakdown_field``. Numbers or arrays."""
    code = select(
        electric_field(voltage, lam, p) > breakdown_field, FailureCode.BREAKDOWN.value, FailureCode.NONE.value
    )
    code = select((lam <= 0.0) | (part_b_tension(lam, p) <= 0.0), FailureCode.LOSS_OF_TENSION.value, code)
    return select(isfinite(lam) & isfinite(lam_dot), code, FailureCode.NUMERICAL.value)


@jitable
def derivatives(state: tuple, voltage, p: MembraneParams, load=0.0) -> tuple:
    """Right-hand side of Eq. (1) with the viscoelastic branches, for a voltage on Part A and an
    external ``load`` on the mass (N, positive the way the voltage pushes it; 0 in the paper).

    ``state`` is the tuple ``(lam, lam_dot, q_1, ..., q_n)``, of floats (one plant) or of arrays (a
    batch); the result is the tuple of their rates. The branches relax as ``q_k' = (lam - q_k) / tau_k``.
    """
    lam = state[0]
    lam_dot = state[1]
    shape = spring_shape(lam, p)
    force = p.G * p.mu * shape + electrostatic_factor(lam, p) * voltage * voltage - p.c * lam_dot + load / p.L1
    rates = state
    for k in range(len(state) - 2):
        q_k = state[2 + k]
        force = force + branch_force(shape, q_k, p.visco_mu[k], p)
        rates = replaced(rates, 2 + k, (lam - q_k) / p.visco_tau[k])
    return replaced(replaced(rates, 0, lam_dot), 1, force / p.M)


def rest_state(p: MembraneParams, lam=None) -> tuple:
    """The state at rest, with every branch relaxed, at stretch ``lam`` (default: the prestretch)."""
    lam = p.prestretch1 if lam is None else lam
    zero = 0.0 * np.asarray(lam) if np.ndim(lam) else 0.0
    return (lam, zero, *([lam] * p.n_branches))


def static_voltage(x, p: MembraneParams):
    """Voltage (V) that holds the mass at displacement ``x`` (m) at equilibrium (branches relaxed).

    Returns NaN where no non-negative voltage can (a displacement below zero needs a pull).
    """
    lam = stretch(x, p)
    phi_sq = -elastic_force(lam, p) / electrostatic_factor(lam, p)
    return np.sqrt(np.where(phi_sq >= 0, phi_sq, np.nan))


def inverse_voltage_squared(lam, lam_dot, lam_ddot, p: MembraneParams):
    """Eq. (2) before the square root: the squared voltage that makes the elastic-only model follow
    the stretch trajectory ``(lam, lam_dot, lam_ddot)``. Negative where the actuator would have to pull."""
    required = p.M * lam_ddot + p.c * lam_dot - elastic_force(lam, p)
    return required / electrostatic_factor(lam, p)


def linear_stiffness(p: MembraneParams, lam=None):
    """-d(elastic force)/d(lam) at ``lam`` (default: the prestretch, at zero voltage), N per unit stretch.

    A central difference of :func:`elastic_force` (relative error ~1e-9), so it holds for the Gent
    energy too; for the paper's neo-Hookean membrane it is 2765.3 N per unit stretch.
    """
    lam = p.prestretch1 if lam is None else lam
    h = 1e-5
    return -(elastic_force(lam + h, p) - elastic_force(lam - h, p)) / (2.0 * h)


def natural_frequency(p: MembraneParams, include_branches: bool = False):
    """Linearised undamped natural frequency (Hz) about the prestretch.

    With ``include_branches`` the Maxwell branches count as springs (the high-frequency limit).
    """
    k = linear_stiffness(p)
    if include_branches:
        k = k * (p.mu + sum(p.visco_mu)) / p.mu
    return math.sqrt(k / p.M) / (2.0 * math.pi)


def damping_ratio(p: MembraneParams):
    """Linearised damping ratio about the prestretch, ``c / (2 sqrt(k M))``."""
    return p.c / (2.0 * math.sqrt(linear_stiffness(p) * p.M))
