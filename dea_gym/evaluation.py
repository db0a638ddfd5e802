"""Running an agent on a task and plant, and the paper's tracking metrics."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from dea_gym.agents.base import AgentContext
from dea_gym.envs.dea_actuator import DEAActuatorEnv, failure_name
from dea_gym.physics.params import PAPER
from dea_gym.plant import PlantConfig, RandomizeArg, profile_model
from dea_gym.tasks import OSCILLATION_WINDOW, Stair, Trajectory

UM = 1e-6


class AgentLike(Protocol):
    """What :func:`run_episode` needs of an agent (every :class:`dea_gym.agents.Agent` has it)."""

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
    act_ms_mean: float = math.nan
    """Wall-clock time of the agent's ``act`` per control period, ms: the mean over the episode ..."""
    act_ms_max: float = math.nan
    """... and the worst (machine-dependent, so never part of ``metrics``)."""


def tracking_metrics(episode: Episode, task: Trajectory) -> dict[str, Any]:
    """The paper's figures of merit, in µm (the edge of the SI world).

    ``e_rms`` (true displacement), ``e_rms_meas`` (measured, as the paper's laser sensor saw it),
    ``max_abs_e``, ``rel_e_rms`` (% of the task's range), ``v_rms`` and ``dv_rms`` (rms voltage and
    rms voltage change per control period, from 0 V at the start, kV) and, for a stair, per stair
    ``i`` (1-based): ``stair{i}_osc`` and ``stair{i}_steady`` (e_rms in its first 0.4 s and in the
    rest, as in the paper's Fig. 5; ``_meas`` on the measured displacement) and ``stair{i}_final``
    (mean measured displacement over its last 0.2 s).

    The sample arrays may have shape ``(n,)`` (one run: Python floats out) or ``(n, batch)``
    (a batch of runs: arrays of shape ``(batch,)`` out).
    """
    e = episode.x - episode.x_ref
    e_meas = episode.x_meas - episode.x_ref
    lo, hi = task.value_range()
    span = max(hi - lo, 1e-12)
    m: dict[str, Any] = {
        "e_rms": _rms(e) / UM,
        "e_rms_meas": _rms(e_meas) / UM,
        "max_abs_e": _out(np.max(np.abs(e), axis=0)) / UM,
        "rel_e_rms": 100.0 * _rms(e) / span,
        "v_rms": _rms(episode.voltage) / 1e3,
        "dv_rms": _rms(np.diff(episode.voltage, prepend=0.0, axis=0)) / 1e3,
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
            m[f"stair{i + 1}_osc_meas"] = _rms(e_meas[osc]) / UM
            m[f"stair{i + 1}_steady_meas"] = _rms(e_meas[steady]) / UM
            m[f"stair{i + 1}_final"] = _out(np.mean(episode.x_meas[final], axis=0)) / UM if final.any() else math.nan
    return m


def _out(a):
    return float(a) if np.ndim(a) == 0 else np.asarray(a)


def _rms(a: np.ndarray):
    return _out(np.sqrt(np.mean(np.square(a), axis=0))) if len(a) else math.nan


def run_episode(
    agent: AgentLike,
    task: str | Trajectory,
    plant: str | PlantConfig = "nominal",
    dt: float = 1e-3,
    seed: int = 0,
    randomize: RandomizeArg = False,
) -> Episode:
    """Run ``agent`` for one episode of ``task`` on ``plant`` and return the samples and metrics.

    The env is reset with ``seed`` (which fixes the randomised plant and the sensor noise). The
    agent's context tells it the plant's identified model (:func:`dea_gym.plant.profile_model`: the
    paper's for a named profile or a ``PlantConfig``, the rig's for a profile file) and runs its
    open-loop experiments on that plant instance (seeded from ``seed``); their simulated time is the
    metric ``experiment_s``. The run lasts the task's duration or ends
    at a physical failure.
    """
    env = DEAActuatorEnv(task=task, plant=plant, dt=dt, randomize=randomize)
    obs, info = env.reset(seed=seed)
    model = profile_model(plant) if isinstance(plant, str) else PAPER
    context = AgentContext.for_plant(env.plant.config, dt, seed, model=model)
    agent.reset(env.task, context)
    rows, act_s = [], []
    for _ in range(env.max_episode_steps):
        start = time.perf_counter()
        action = agent.act(obs)
        act_s.append(time.perf_counter() - start)
        obs, _, terminated, _, info = env.step(action)
        rows.append((info["t"], info["x"], info["x_meas"], info["x_ref"], info["voltage"]))
        if terminated:
            break
    episode = Episode(*np.array(rows).T, failure=failure_name(info["failure"]))
    episode.act_ms_mean, episode.act_ms_max = 1e3 * float(np.mean(act_s)), 1e3 * float(np.max(act_s))
    episode.metrics = tracking_metrics(episode, env.task) | dict(agent.stats)
    episode.metrics["experiment_s"] = context.experiments.seconds
    env.close()
    return episode
