"""PID on the measured displacement, with back-calculation anti-windup and a filtered derivative.

The controller computes an electrostatic force (N per unit stretch) and the agent turns it into a
voltage with the square-root linearisation of :class:`baselines.linear_model.LinearModel`, so its
gains are those of a loop around the linear model ``M lam'' + c lam' + k dlam = w``. Gains are
normalised by the model's static stiffness ``k / L1A``: ``kp = 1`` pushes with the static force that
would hold the mass ``e`` away from where it is.

Tuning: the gains in ``baselines/configs/pid.yaml`` come from :mod:`baselines.tune_pid`, a
Nelder-Mead search that minimises the mean e_rms over references of the *training distribution*
(``sample_training_task``) on plants drawn around the paper's identified model (default
randomisation ranges) with an assumed sensor noise; never on the evaluation tasks or plants.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from importlib import resources
from typing import Any

import numpy as np

from baselines.base import Agent
from baselines.latency import LATENCY_FAMILY, estimate_latency
from baselines.linear_model import LinearModel
from baselines.observation import measured_displacement
from dea_gym.agents import AgentContext, Knowledge
from dea_gym.physics import model
from dea_gym.physics.params import check_range
from dea_gym.tasks import Trajectory


@dataclass(frozen=True)
class PIDGains:
    """Gains of one PID loop, normalised by the model's static stiffness ``k / L1A``."""

    kp: float
    """Proportional gain (dimensionless)."""
    ki: float
    """Integral gain, 1/s."""
    kd: float
    """Derivative gain, s."""
    tf: float
    """Time constant of the first-order derivative filter, s."""
    tt: float
    """Tracking time constant of the back-calculation anti-windup, s (``inf``: no anti-windup)."""

    def __post_init__(self) -> None:
        for name in ("kp", "ki", "kd"):
            check_range(f"PIDGains.{name}", getattr(self, name), low_inclusive=True, high=1e6)
        check_range("PIDGains.tf", self.tf, high=10.0)
        check_range("PIDGains.tt", self.tt, allow_inf=True)


def load_gains(section: str) -> PIDGains:
    """The gains called ``section`` in ``baselines/configs/pid.yaml``."""
    import yaml

    text = resources.files("baselines").joinpath("configs/pid.yaml").read_text()
    config: dict[str, Any] = yaml.safe_load(text)
    if section not in config:
        raise ValueError(f"pid.yaml: section must be one of {sorted(config)}; got {section!r}")
    names = {f.name for f in fields(PIDGains)}
    return PIDGains(**{k: float(v) for k, v in config[section].items() if k in names})


class PIDLoop:
    """Discrete PID on the error ``e = x_ref - x_meas`` (m), output in N per unit stretch.

    - P and I act on the error; the integral is advanced by forward Euler.
    - D acts on ``x_ref' - x_meas'``: the reference's analytic velocity minus the measurement's
      derivative through the first-order filter ``s / (tf s + 1)`` (backward Euler), so a stair's
      jump gives no derivative kick and the sensor noise is rolled off above ``1 / (2 pi tf)``.
    - Back-calculation anti-windup: the integral is also driven by ``(u_applied - u_wanted) / tt``,
      so while the output saturates it settles where the output just reaches the limit instead of
      growing without bound.
    """

    def __init__(self, gains: PIDGains, scale: float, dt: float) -> None:
        self.gains, self.scale, self.dt = gains, scale, dt
        self.integral = 0.0
        """The integral term, in metres of static-force equivalent (output / scale)."""
        self._rate = 0.0
        self._y_prev: float | None = None

    def update(self, error: float, y: float, ref_velocity: float, low: float, high: float) -> float:
        """The output (N per unit stretch) limited to ``[low, high]`` for this period."""
        g, dt = self.gains, self.dt
        if self._y_prev is None:
            self._y_prev = y
        self._rate = (g.tf * self._rate + (y - self._y_prev)) / (g.tf + dt)
        self._y_prev = y
        wanted = self.scale * (g.kp * error + self.integral + g.kd * (ref_velocity - self._rate))
        applied = min(max(wanted, low), high)
        windup = 0.0 if math.isinf(g.tt) else (applied - wanted) / (self.scale * g.tt)
        self.integral += dt * (g.ki * error + windup)
        return applied


class PIDAgent(Agent):
    """PID on the measured displacement alone (no feedforward), gains from ``pid.yaml`` section ``pid``.

    Uses: the reference and its analytic velocity, the sensor's readings, the paper's identified
    parameters (``context.model``) for the linearised model that sets the force scale and the
    square-root linearisation ``Phi = sqrt(w / f(lam_ref))``, and one step experiment (eight 30 ms
    steps) that measures the sensor's latency (:mod:`baselines.latency`): the reading is compared
    with the reference of that many periods ago. No trials.
    ``stats["saturated"]`` counts the periods where the voltage hit 0 or ``v_max``.
    """

    name = "pid"
    summary = (
        "PID on the measured displacement, force-linearised, back-calculation anti-windup, filtered "
        "derivative; gains by Nelder–Mead on training references on randomised twins and Eq. (1) itself, "
        "keeping at least 3 dB of gain and 30° of phase margin on each (`baselines/configs/pid.yaml`, `python"
        " -m baselines.tune_pid`; the margins: `python -m baselines.pid_margins`)"
    )
    feedback = True
    section = "pid"
    knowledge = Knowledge(model="paper Eq. (1)", identified=LATENCY_FAMILY, simulator_family=True, preview=False)

    def __init__(self, gains: PIDGains | None = None) -> None:
        super().__init__()
        self.gains = gains if gains is not None else load_gains(self.section)

    def reset(self, task: Trajectory, context: AgentContext) -> None:
        self.task, self.context = task, context
        self.linear = LinearModel(context.model)
        self.loop = PIDLoop(self.gains, self.linear.stiffness_per_m, context.dt)
        n = task.steps(context.dt)
        t = np.arange(n) * context.dt
        self._ref = task.position(t)
        self._ref_velocity = task.velocity(t)
        self._lam_ref = model.stretch(self._ref, context.model)
        self.stats = {"saturated": 0}
        self._base = self.base_forces(task, context)
        self.latency = estimate_latency(context)
        self.stats["latency"] = self.latency
        self._k = 0

    def base_forces(self, task: Trajectory, context: AgentContext) -> np.ndarray:
        """The force (N per unit stretch) applied before feedback, per period: none for plain PID."""
        return np.zeros(task.steps(context.dt))

    def act(self, obs: np.ndarray) -> np.ndarray:
        k = min(self._k, len(self._ref) - 1)
        self._k += 1
        y = measured_displacement(obs)
        v_max = self.context.v_max
        top = float(self.linear.force(v_max, self._lam_ref[k]))
        base = self._base[k]
        seen = max(k - self.latency, 0)  # the reading shows the displacement of ``latency`` periods ago
        w = base + self.loop.update(self._ref[seen] - y, y, self._ref_velocity[seen], -base, top - base)
        if w <= 0.0 or w >= top:
            self.stats["saturated"] += 1
        voltage = float(self.linear.voltage(w, self._lam_ref[k], v_max))
        return np.array([self.context.voltage_to_action(voltage)], dtype=np.float32)
