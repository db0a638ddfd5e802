"""Running an agent on a task and plant, and the paper's tracking metrics."""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np
from gymnasium.vector import AutoresetMode

from dea_gym.agents.base import AgentContext
from dea_gym.envs.dea_actuator import DEAActuatorEnv, failure_name
from dea_gym.physics.params import PAPER
from dea_gym.plant import PlantConfig, RandomizeArg, profile_model
from dea_gym.tasks import OSCILLATION_WINDOW, Stair, Trajectory

if TYPE_CHECKING:
    from dea_gym.agents.batch import AgentBatch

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
    context = _context(env, plant, seed)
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
    env.close()
    return _measured(episode, env.task, agent.stats, context, act_s)


def run_episodes(
    batch: AgentBatch,
    task: str | Trajectory | Sequence[str | Trajectory],
    plant: str | PlantConfig = "nominal",
    dt: float = 1e-3,
    seeds: Sequence[int] = (0,),
    randomize: RandomizeArg | Sequence[RandomizeArg] = False,
) -> list[Episode]:
    """Run the ``len(seeds)`` episodes of ``batch`` (:class:`dea_gym.agents.batch.AgentBatch`) on
    ``task`` and ``randomize`` (each one for all, or a list of one per episode) and ``plant``
    together, episode ``i`` reset with ``seeds[i]``, and return them as :func:`run_episode` would one by one: the same
    numbers, from one vector env (:class:`dea_gym.envs.vector.DEAActuatorVectorEnv`, whose sub-envs
    are the scalar env's, each on its task) stepped once per control period for all until the
    last ends, with one call of the batch. Each episode's context is made as :func:`run_episode`
    makes it; its ``act_ms`` is its share of the batch's time per period
    (:meth:`~dea_gym.agents.batch.AgentBatch.timed_act`)."""
    from dea_gym.envs.vector import DEAActuatorVectorEnv

    n = len(seeds)
    if batch.n != n:
        raise ValueError(f"the batch acts for {batch.n} episodes; got {n} seeds")
    tasks = list(task) if isinstance(task, (list, tuple)) else [task] * n
    if len(tasks) != n:
        raise ValueError(f"task must be one task or a list of {n}, one per seed; got {len(tasks)}")
    randomizes = list(randomize) if isinstance(randomize, (list, tuple)) else [randomize] * n
    if len(randomizes) != n:
        raise ValueError(f"randomize must be one value or a list of {n}, one per seed; got {len(randomizes)}")
    if any(isinstance(t, str) and t == "train" for t in tasks):
        raise ValueError("run_episodes plays one reference: task must be a task's name or a Trajectory, not 'train'")
    envs = DEAActuatorVectorEnv(
        n, autoreset_mode=AutoresetMode.DISABLED, tasks=tasks, plant=plant, dt=dt, randomizes=randomizes
    )
    contexts = []
    for task_i, randomize_i, seed in zip(tasks, randomizes, seeds, strict=True):  # as run_episode's env draws it
        env = DEAActuatorEnv(task=task_i, plant=plant, dt=dt, randomize=randomize_i)
        env.reset(seed=seed)
        contexts.append(_context(env, plant, seed))
    obs, info = envs.reset(seed=list(seeds))
    the_tasks = envs.tasks
    batch.reset(the_tasks, contexts)
    steps = envs.max_episode_steps
    samples = np.empty((steps, 5, n))
    length = envs.max_steps.copy()
    failure = np.zeros(n, dtype=np.int64)
    alive = np.ones(n, dtype=bool)
    actions = np.zeros(n, dtype=np.float32)
    for k in range(steps):
        actions[alive] = np.asarray(batch.timed_act(obs, alive)).reshape(n)[alive]
        obs, _, terminated, truncated, info = envs.step(actions)
        samples[k] = [info["t"], info["x"], info["x_meas"], info["x_ref"], info["voltage"]]
        ended = alive & terminated
        length[ended], failure[ended] = k + 1, info["failure"][ended]
        alive &= ~(terminated | truncated)
        if not alive.any():
            break
    stats = batch.stats
    episodes = []
    for i in range(n):
        episode = Episode(*samples[: length[i], :, i].T, failure=failure_name(int(failure[i])))
        episodes.append(_measured(episode, the_tasks[i], stats[i], contexts[i], batch.act_seconds[i]))
    return episodes


def _context(env: DEAActuatorEnv, plant: str | PlantConfig, seed: int) -> AgentContext:
    """The agent's context for ``env``'s episode reset with ``seed`` (:func:`run_episode`)."""
    model = profile_model(plant) if isinstance(plant, str) else PAPER
    return AgentContext.for_plant(env.plant.config, env.dt, seed, model=model)


def _measured(
    episode: Episode, task: Trajectory, stats: dict[str, float], context: AgentContext, act_s: Sequence[float]
) -> Episode:
    """``episode`` with its metrics (:func:`tracking_metrics`, the agent's ``stats``, the seconds of
    its experiments) and the agent's time per period."""
    episode.act_ms_mean, episode.act_ms_max = 1e3 * float(np.mean(act_s)), 1e3 * float(np.max(act_s))
    episode.metrics = tracking_metrics(episode, task) | dict(stats)
    episode.metrics["experiment_s"] = context.experiments.seconds
    return episode
