"""The paper's Eq. (2) sampled for a zero-order hold: the voltage of each control period that makes
Eq. (1) follow a reference (:func:`feedforward_voltages`), and the same with the membrane's Maxwell
branches (:func:`visco_voltages`). The feedforward agents (``baselines.feedforward``,
``baselines.visco_feedforward``), the paper's experiments (:mod:`dea_gym.experiments`) and the
reference optimum's starting point (:mod:`dea_gym.benchmark.oracle`) use them."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from scipy.signal import lfilter

from dea_gym.physics import model
from dea_gym.physics.params import MembraneParams

if TYPE_CHECKING:
    from dea_gym.tasks import Trajectory


def feedforward_voltages(task: Trajectory, dt: float, n_steps: int, p: MembraneParams) -> tuple[np.ndarray, int]:
    """Voltage to hold over each control period ``[t_k, t_k + dt)`` so that Eq. (1) with parameters
    ``p`` follows ``task``; returns ``(voltages V, number of periods clipped at 0 V)``.

    Eq. (2) solved at the sample instants and held would lag the reference by half a period (the
    zero-order hold). Instead the squared voltage of each period balances the *average* force that
    the trajectory needs over it: ``M dv/dt`` from the velocity change across the period (which
    also carries the impulse of a triangle's corner, split between the two periods that meet
    there), and the damping and elastic forces and the Maxwell factor by Simpson's rule inside
    the period. A stair's jumps carry no impulse, so a stair gets voltage steps with the jump
    ignored, as in the paper. Where Eq. (2) asks for a negative squared voltage (the actuator
    would have to pull) the voltage is clipped to 0 and counted.
    """
    t0 = np.arange(n_steps) * dt
    tiny = 1e-9 * dt
    inside = (t0 + tiny, t0 + 0.5 * dt, t0 + dt - tiny)
    weights = (1.0 / 6.0, 4.0 / 6.0, 1.0 / 6.0)

    edges = np.arange(n_steps + 1) * dt
    v_edges = 0.5 * (task.velocity(edges - tiny) + task.velocity(edges + tiny))
    v_edges[0] = 0.0  # the plant starts at rest
    force = p.M * np.diff(v_edges) / (dt * p.L1)
    factor = np.zeros(n_steps)
    for t, w in zip(inside, weights, strict=True):
        lam = model.stretch(task.position(t), p)
        force = force + w * (p.c * task.velocity(t) / p.L1 - model.elastic_force(lam, p))
        factor = factor + w * model.electrostatic_factor(lam, p)
    phi_sq = force / factor
    clipped = int(np.count_nonzero(phi_sq < 0.0))
    return np.sqrt(np.maximum(phi_sq, 0.0)), clipped


def branch_states(lam: np.ndarray, taus: tuple[float, ...], dt: float, start: float) -> list[np.ndarray]:
    """Stretch of each branch driven by the stretch record ``lam`` (one sample per ``dt``, starting
    from ``start`` relaxed): the exact solution of ``q' = (lam - q) / tau`` for a held ``lam``."""
    out = []
    for tau in taus:
        a = np.exp(-dt / tau)
        q, _ = lfilter([1.0 - a], [1.0, -a], lam, zi=[a * start])
        out.append(q)
    return out


def visco_voltages(task: Trajectory, dt: float, n: int, p: MembraneParams) -> tuple[np.ndarray, int]:
    """Eq. (2) of ``p`` with its Maxwell branches: the voltage per period that makes the model follow
    ``task``; returns ``(voltages V, periods clipped at 0 V)``."""
    elastic_only = p.replace(visco_mu=(), visco_tau=())
    volts, _ = feedforward_voltages(task, dt, n, elastic_only)
    mid = (np.arange(n) + 0.5) * dt
    lam = model.stretch(task.position(mid), p)
    shape = model.spring_shape(lam, p)
    branches = sum(
        model.branch_force(shape, q, mu_k, p)
        for q, mu_k in zip(branch_states(lam, p.visco_tau, dt, p.prestretch1), p.visco_mu, strict=True)
    )
    phi_sq = volts * volts - branches / model.electrostatic_factor(lam, p)
    return np.sqrt(np.maximum(phi_sq, 0.0)), int(np.count_nonzero(phi_sq < 0.0))
