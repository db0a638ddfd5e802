"""The paper's Eq. (2) sampled for a zero-order hold: the voltage of each control period that makes
Eq. (1) follow a reference. The feedforward agent (``baselines.feedforward``) and the paper's
experiments (:mod:`dea_gym.experiments`) both use it."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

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
