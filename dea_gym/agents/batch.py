"""Episodes played together: an :class:`AgentBatch` acts for ``n`` episodes at once.

The benchmark steps a group of episodes (one agent, one plant profile, each episode on its task)
in lockstep through the vector env (:func:`dea_gym.evaluation.run_episodes`): one call of the
batch per control period. An agent that can act for many episodes in one call (a neural policy: one forward
pass for all of them) returns its own batch from :meth:`dea_gym.agents.Agent.batch`; any other
agent is played as :class:`Lockstep`, ``n`` copies of it, each called exactly as
:func:`dea_gym.evaluation.run_episode` calls one, so the numbers are those of one-episode runs.
"""

from __future__ import annotations

import time
from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING

import numpy as np

from dea_gym.tasks import Trajectory

if TYPE_CHECKING:
    from dea_gym.agents.base import Agent, AgentContext


class AgentBatch(ABC):
    """``n`` episodes, each on its task, acted for together.

    ``stats`` holds each episode's :attr:`dea_gym.agents.Agent.stats`; ``act_seconds`` each
    episode's wall-clock seconds of acting, one entry per period it acted in (:meth:`timed_act`).
    """

    def __init__(self, n: int) -> None:
        if not isinstance(n, int) or n < 1:
            raise ValueError(f"a batch needs n >= 1 episodes; got {n!r}")
        self.n = n
        self.act_seconds: list[list[float]] = [[] for _ in range(n)]

    @property
    def stats(self) -> list[dict[str, float]]:
        """Each episode's stats (reported with its metrics); none by default."""
        return [{} for _ in range(self.n)]

    @abstractmethod
    def reset(self, tasks: Sequence[Trajectory], contexts: Sequence[AgentContext]) -> None:
        """Prepare episode ``i`` on ``tasks[i]`` with ``contexts[i]`` (as :meth:`Agent.reset`)."""

    @abstractmethod
    def act(self, obs: np.ndarray, alive: np.ndarray) -> np.ndarray:
        """The actions, shape ``(n,)``, for observations ``obs``, shape ``(n, N_OBS)``; the rows
        not ``alive`` (a boolean mask: their episodes ended) are not acted for, their actions ignored."""

    def timed_act(self, obs: np.ndarray, alive: np.ndarray) -> np.ndarray:
        """:meth:`act`, its time shared equally among the ``alive`` episodes' :attr:`act_seconds`."""
        start = time.perf_counter()
        actions = self.act(obs, alive)
        share = (time.perf_counter() - start) / max(int(alive.sum()), 1)
        for i in np.flatnonzero(alive):
            self.act_seconds[i].append(share)
        return actions


class Lockstep(AgentBatch):
    """``agents``, one per episode, each reset and called as a one-episode run calls it (and timed
    on its own): the batch of any agent."""

    def __init__(self, agents: Sequence[Agent]) -> None:
        super().__init__(len(agents))
        self.agents = list(agents)
        self._actions = np.zeros(self.n, dtype=np.float32)

    @property
    def stats(self) -> list[dict[str, float]]:
        return [agent.stats for agent in self.agents]

    def reset(self, tasks: Sequence[Trajectory], contexts: Sequence[AgentContext]) -> None:
        for agent, task, context in zip(self.agents, tasks, contexts, strict=True):
            agent.reset(task, context)

    def act(self, obs: np.ndarray, alive: np.ndarray) -> np.ndarray:
        for i in np.flatnonzero(alive):
            start = time.perf_counter()
            self._actions[i] = np.asarray(self.agents[i].act(obs[i])).reshape(-1)[0]
            self.act_seconds[i].append(time.perf_counter() - start)
        return self._actions.copy()

    def timed_act(self, obs: np.ndarray, alive: np.ndarray) -> np.ndarray:
        """:meth:`act`, which times each agent's own call."""
        return self.act(obs, alive)


def agent_batch(make: Callable[[], Agent], n: int) -> tuple[Agent, AgentBatch]:
    """An agent made by ``make`` and the batch of ``n`` episodes it plays: its own
    (:meth:`Agent.batch`) or, if it has none, :class:`Lockstep` of it and ``n - 1`` more made by ``make``."""
    first = make()
    batch = first.batch(n)
    if batch is None:
        batch = Lockstep([first, *(make() for _ in range(n - 1))])
    return first, batch
