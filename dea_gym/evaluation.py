"""Running an agent on a task and plant, and the paper's tracking metrics."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from dea_gym.envs.dea_actuator import DEAActuatorEnv
from dea_gym.physics.params import PAPER, MembraneParams
from dea_gym.plant import V_MAX, PlantConfig, RandomizeArg, run_open_loop
from dea_gym.sysid import Record
from dea_gym.tasks import OSCILLATION_WINDOW, Stair, Trajectory

UM = 1e-6


@dataclass
class AgentContext:
    """What an agent may know and do before an episode: the control period, the amplifier's range,
    the paper's identified model, and open-loop experiments on the plant instance it will control.
    Never the instance's hidden parameters.

    ``run_open_loop(voltages)`` applies one voltage per control period to a fresh copy of the
    episode's plant instance (at rest, its own sensor noise) and returns the :class:`Record` of
    what the sensor saw: the identification signals of ``dea_gym.tasks.identification`` or, for
    agents that declare ``trials``, earlier attempts at the task. ``experiment_seconds`` adds up
    the simulated time so the leaderboard can report it. ``plant_config`` is the hidden plant that
    ``run_open_loop`` simulates: agents must never read it (the benchmark's one honesty rule).
    """

    dt: float
    model: MembraneParams = PAPER
    v_max: float = V_MAX
    plant: str = "nominal"
    plant_config: PlantConfig | None = field(default=None, repr=False)
    seed: int = 0
    experiment_seconds: float = 0.0
    _experiments: int = field(default=0, repr=False)

    def run_open_loop(self, voltages) -> Record:
        """Run ``voltages`` (V, one per period of ``dt``) open loop on a copy of the plant instance."""
        if self.plant_config is None:
            raise ValueError("run_open_loop needs a plant: this AgentContext was made without plant_config")
        volts = np.asarray(voltages, dtype=float)
        if volts.ndim != 1 or not np.all(np.isfinite(volts)):
            raise ValueError("run_open_loop: voltages must be a finite 1-D array (V per control period)")
        self._experiments += 1
        rng = np.random.default_rng([self.seed, 1_000_003, self._experiments])
        response = run_open_loop(self.plant_config, volts, self.dt, rng)
        self.experiment_seconds += len(volts) * self.dt
        return Record(t=response.t, voltage=volts, x=response.x_meas)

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

    The env is reset with ``seed`` (which fixes the randomised plant and the sensor noise). The run
    lasts the task's duration or ends at a physical failure.
    """
    env = DEAActuatorEnv(task=task, plant=plant, dt=dt, randomize=randomize)
    obs, info = env.reset(seed=seed)
    context = AgentContext(dt=dt, plant=env.plant_name, plant_config=env.plant.config, seed=seed)
    agent.reset(env.task, context)
    rows = []
    for _ in range(env.max_episode_steps):
        obs, _, terminated, _, info = env.step(agent.act(obs))
        rows.append((info["t"], info["x"], info["x_meas"], info["x_ref"], info["voltage"]))
        if terminated:
            break
    episode = Episode(*np.array(rows).T, failure=info["failure"])
    episode.metrics = tracking_metrics(episode, env.task) | dict(agent.stats)
    episode.metrics["experiment_s"] = context.experiment_seconds
    env.close()
    return episode
