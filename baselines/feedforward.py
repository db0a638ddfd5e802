"""The paper's feedforward controller: Eq. (2), the inverse of Eq. (1), fed the desired trajectory."""

from __future__ import annotations

import math

import numpy as np

from baselines.base import Agent
from dea_gym.agents import AgentContext, Knowledge
from dea_gym.physics import model
from dea_gym.physics.params import MembraneParams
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


def lag_inverse(phi_sq: np.ndarray, bandwidth: float, dt: float, v_max: float) -> np.ndarray:
    """Demanded voltage per period (V) whose output, through a first-order amplifier lag of
    ``bandwidth`` Hz starting at 0 V, has the mean square ``phi_sq`` (V^2) over each period.

    Over a period with demand ``u`` the output is ``u + (v0 - u) exp(-s / tau)``; its mean square is
    ``alpha u^2 + beta u + gamma`` with the period-averages ``A`` of ``exp(-s / tau)`` and ``B`` of
    its square: solved period by period (exact for the model), at 0 V where even 0 V leaves more
    than wanted and within ``[0, v_max]``."""
    if math.isinf(bandwidth):
        return np.sqrt(np.clip(phi_sq, 0.0, v_max * v_max))
    tau = 1.0 / (2.0 * math.pi * bandwidth)
    a = math.exp(-dt / tau)
    mean_decay, mean_decay_sq = tau * (1.0 - a) / dt, tau * (1.0 - a * a) / (2.0 * dt)
    alpha = 1.0 - 2.0 * mean_decay + mean_decay_sq
    out, v0 = np.empty(len(phi_sq)), 0.0
    for k, target in enumerate(phi_sq):
        beta, gamma = 2.0 * v0 * (mean_decay - mean_decay_sq), v0 * v0 * mean_decay_sq
        u = (
            0.0
            if target <= gamma
            else (-beta + math.sqrt(beta * beta + 4.0 * alpha * (target - gamma))) / (2.0 * alpha)
        )
        out[k] = u = min(u, v_max)
        v0 = u + (v0 - u) * a
    return out


class Feedforward(Agent):
    """Gu et al.'s feedforward: Eq. (2) with the paper's identified parameters (M = 17.5 g,
    c = 0.696 N s/m, mu = 562.01 kPa, eps = 2.39e-11 F/m), computed from the desired trajectory
    before the episode and sampled for the zero-order hold (see :func:`feedforward_voltages`).

    Uses: the reference and ``context.model`` (the paper's parameters). It ignores the measurements.
    ``stats["clipped"]`` counts the periods where Eq. (2) asked for a negative squared voltage.
    """

    name = "feedforward"
    knowledge = Knowledge(model="paper Eq. (1)", preview=True)

    def reset(self, task: Trajectory, context: AgentContext) -> None:
        self._context = context
        self._voltages, clipped = feedforward_voltages(task, context.dt, task.steps(context.dt), context.model)
        self.stats = {"clipped": clipped}
        self._k = 0

    def act(self, obs: np.ndarray) -> np.ndarray:
        v = self._voltages[min(self._k, len(self._voltages) - 1)]
        self._k += 1
        return np.array([self._context.voltage_to_action(v)], dtype=np.float32)
