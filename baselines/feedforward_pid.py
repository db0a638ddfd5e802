"""The paper's feedforward plus a PID loop that corrects the residual error."""

from __future__ import annotations

import numpy as np

from baselines.feedforward import feedforward_voltages
from baselines.latency import LATENCY_FAMILY
from baselines.pid import PIDAgent
from dea_gym.agents import AgentContext, Knowledge
from dea_gym.tasks import Trajectory


class FeedforwardPID(PIDAgent):
    """Eq. (2) feedforward (:func:`baselines.feedforward.feedforward_voltages`, unchanged) with a PID
    on the measured error added in the force domain: ``Phi^2 = Phi_ff^2 + w_pid / f(lam_ref)``.
    The loop's saturation limits are what is left between the feedforward and 0 / ``v_max``, so the
    anti-windup sees the real limits. Gains from ``pid.yaml`` section ``feedforward+pid``, tuned
    like ``pid`` (see :mod:`baselines.pid`).

    Uses: the reference, the sensor's readings, the paper's identified parameters
    (``context.model``) and the latency experiment of ``pid`` (eight 30 ms steps). No trials.
    """

    name = "feedforward+pid"
    summary = "`feedforward` plus that PID on the residual"
    feedback = True
    section = "feedforward+pid"
    knowledge = Knowledge(model="paper Eq. (1)", identified=LATENCY_FAMILY, simulator_family=True, preview=True)

    def base_forces(self, task: Trajectory, context: AgentContext) -> np.ndarray:
        volts, clipped = feedforward_voltages(task, context.dt, task.steps(context.dt), context.model)
        self.stats["clipped"] = clipped
        return self.linear.force(volts, self._lam_ref)
