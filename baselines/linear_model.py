"""Eq. (1) linearised about the prestretch at rest: the model that the classical agents tune on.

With the input taken as the electrostatic force ``w = f(lam) Phi^2`` (N per unit stretch, ``f`` the
electrostatic factor of :func:`dea_gym.physics.model.electrostatic_factor`), Eq. (1) about
``lam = lam1p`` is linear in ``w``:

    M lam'' + c lam' + k (lam - lam1p) = w,      x = L1A (lam - lam1p),

with ``k = 2765.3`` N per unit stretch for the paper's parameters. Taking ``w`` as the input and
converting back with ``Phi = sqrt(w / f(lam))`` linearises the actuator's square law exactly; only
the small curvature of the spring over the 110 um range is left out.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm

from dea_gym.physics import model
from dea_gym.physics.params import MembraneParams


@dataclass(frozen=True)
class LinearModel:
    """``M lam'' + c lam' + k dlam = w`` from a :class:`MembraneParams` (the paper's, for honest agents)."""

    p: MembraneParams

    @property
    def stiffness(self) -> float:
        """k, N per unit stretch."""
        return float(model.linear_stiffness(self.p))

    @property
    def stiffness_per_m(self) -> float:
        """Force (N per unit stretch) that holds the mass one metre away from rest: ``k / L1A``."""
        return self.stiffness / self.p.L1

    @property
    def zeta(self) -> float:
        """Damping ratio."""
        return float(model.damping_ratio(self.p))

    def continuous(self, bandwidth: float = math.inf) -> tuple[np.ndarray, np.ndarray]:
        """``(A, B)`` of the state ``(x m, x' m/s)`` driven by ``w`` (N per unit stretch); with a
        finite ``bandwidth`` (Hz) the force reaches the mass through a first-order lag, whose output
        (N per unit stretch) is a third state: the amplifier's lag, linearised in the force."""
        p, k = self.p, self.stiffness
        if math.isinf(bandwidth):
            return np.array([[0.0, 1.0], [-k / p.M, -p.c / p.M]]), np.array([[0.0], [p.L1 / p.M]])
        rate = 2.0 * math.pi * bandwidth
        a = np.array([[0.0, 1.0, 0.0], [-k / p.M, -p.c / p.M, p.L1 / p.M], [0.0, 0.0, -rate]])
        return a, np.array([[0.0], [0.0], [rate]])

    def discrete(self, dt: float, bandwidth: float = math.inf) -> tuple[np.ndarray, np.ndarray]:
        """``(Ad, Bd)`` of the zero-order-hold discretisation over one control period ``dt`` (of
        :meth:`continuous` with ``bandwidth``)."""
        a, b = self.continuous(bandwidth)
        m = len(a)
        aug = np.zeros((m + 1, m + 1))
        aug[:m, :m], aug[:m, m:] = a, b
        e = expm(aug * dt)
        return e[:m, :m], e[:m, m:]

    def frequency_response(self, dt: float, n: int) -> np.ndarray:
        """``X(z) / W(z)`` of the discretised model (m per N per unit stretch) on the ``n``-point rFFT grid:
        the displacement at the end of period ``j`` per force held over period ``j``."""
        ad, bd = self.discrete(dt)
        z = np.exp(2j * math.pi * np.fft.rfftfreq(n))
        # C (zI - Ad)^-1 Bd z: the reading at the end of the period in which the force was held.
        det = (z - ad[0, 0]) * (z - ad[1, 1]) - ad[0, 1] * ad[1, 0]
        return ((z - ad[1, 1]) * bd[0, 0] + ad[0, 1] * bd[1, 0]) / det * z

    def voltage(self, force, lam, v_max: float):
        """The voltage (V) whose electrostatic force at stretch ``lam`` is ``force``, within ``[0, v_max]``."""
        phi_sq = np.asarray(force) / model.electrostatic_factor(lam, self.p)
        return np.sqrt(np.clip(phi_sq, 0.0, v_max * v_max))

    def force(self, voltage, lam):
        """The electrostatic force (N per unit stretch) of ``voltage`` (V) at stretch ``lam``."""
        return model.electrostatic_factor(lam, self.p) * np.square(voltage)
