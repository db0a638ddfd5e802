"""Running an agent on a task and plant, and the paper's tracking metrics."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from dea_gym.envs.dea_actuator import DEAActuatorEnv
from dea_gym.physics.params import PAPER, MembraneParams
from dea_gym.plant import V_MAX, PlantConfig, RandomizeArg
from dea_gym.tasks import OSCILLATION_WINDOW, Stair, Trajectory

UM = 1e-6


@dataclass(frozen=True)
class AgentContext:
    """What an agent may know before an episode: the control period, the amplifier's range and
    the paper's identified model, never the plant instance's hidden parameters."""

    dt: float
    model: MembraneParams = PAPER
    v_max: float = V_MAX
    plant: str = "nominal"

    def voltage_to_action(self, voltage: float) -> float:
        """The env's action for a voltage (V), clipped to ``[-1, 1]``."""
        return min(max(2.0 * voltage / self.v_max - 1.0, -1.0), 1.0)


class AgentLike(Protocol):
    stats: dict[str, float]

    def reset(self, task: Trajectory, context: AgentContext) -> None: ...

    def act(self, obs: np.ndarray) -> np.ndarray: ...


@dataclass
class Episode:
    """One run: the samples after each control period (SI units), the failure and the metrics."""

    t: np.ndarray
    x: np.ndarray
    x_meas: np.ndarray
    x_ref: np.ndarray
    voltage: np.ndarray
    failure: str | None
    metrics: dict[str, Any] = field(default_factory=dict)


def tracking_metrics(episode: Episode, task: Trajectory) -> dict[str, Any]:
    """The paper's figures of merit, in µm (the edge of the SI world).

    ``e_rms`` (true displacement), ``e_rms_meas`` (measured, as the paper's laser sensor saw it),
    ``max_abs_e``, ``rel_e_rms`` (% of the task's range), ``v_rms`` (kV) and, for a stair, per stair
    ``i`` (1-based): ``stair{i}_osc`` and ``stair{i}_steady`` (e_rms in its first 0.4 s and in the
    rest, as in the paper's Fig. 5) and ``stair{i}_final`` (mean displacement over its last 0.2 s).
    """
    e = episode.x - episode.x_ref
    e_meas = episode.x_meas - episode.x_ref
    lo, hi = task.value_range()
    span = max(hi - lo, 1e-12)
    m: dict[str, Any] = {
        "e_rms": _rms(e) / UM,
        "e_rms_meas": _rms(e_meas) / UM,
        "max_abs_e": float(np.max(np.abs(e))) / UM,
        "rel_e_rms": 100.0 * _rms(e) / span,
        "v_rms": _rms(episode.voltage) / 1e3,
        "steps": int(len(e)),
        "failure": episode.failure,
    }
    if isinstance(task, Stair):
        index = task.stair_index(episode.t)
        into = episode.t - index * task.hold
        for i in range(len(task.levels)):
            this = index == i
            osc = this & (into < OSCILLATION_WINDOW)
            steady = this & (into >= OSCILLATION_WINDOW)
            final = this & (into >= task.hold - 0.2)
            m[f"stair{i + 1}_osc"] = _rms(e[osc]) / UM
            m[f"stair{i + 1}_steady"] = _rms(e[steady]) / UM
            m[f"stair{i + 1}_final"] = float(np.mean(episode.x[final])) / UM if final.any() else math.nan
    return m


def _rms(a: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(a)))) if len(a) else math.nan


def run_episode(
    agent: AgentLike,
    task: str | Trajectory,
    plant: str | PlantConfig = "nominal",
    dt: float = 1e-3,
    seed: int = 0,
    randomize: RandomizeArg = False,
) -> Episode:
    """Run ``agent`` for one episode of ``task`` on ``plant`` and return the samples and metrics.

    The env is reset with ``seed`` (which fixes the randomised plant and the sensor noise). The run
    lasts the task's duration or ends at a physical failure.
    """
    env = DEAActuatorEnv(task=task, plant=plant, dt=dt, randomize=randomize)
    obs, info = env.reset(seed=seed)
    agent.reset(env.task, AgentContext(dt=dt, plant=env.plant_name))
    n = env.max_episode_steps
    rows = np.zeros((n, 5))
    k = 0
    for k in range(n):
        obs, _, terminated, _, info = env.step(agent.act(obs))
        rows[k] = (info["t"], info["x"], info["x_meas"], info["x_ref"], info["voltage"])
        if terminated:
            k += 1
            break
    else:
        k = n
    rows = rows[:k]
    episode = Episode(*rows.T, failure=info["failure"])
    episode.metrics = tracking_metrics(episode, env.task) | dict(agent.stats)
    env.close()
    return episode
