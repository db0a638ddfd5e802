"""The paper's feedforward controller: Eq. (2), the inverse of Eq. (1), fed the desired trajectory."""

from __future__ import annotations

import math

import numpy as np

from baselines.base import Agent
from dea_gym.agents import AgentContext, Knowledge
from dea_gym.physics.feedforward import feedforward_voltages
from dea_gym.tasks import Trajectory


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
    summary = "the paper's Eq. (2), sampled for the zero-order hold"
    feedback = False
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
