"""The one interface every agent implements, classical controllers and learned policies alike."""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

from dea_gym.evaluation import AgentContext
from dea_gym.tasks import Trajectory


class Agent(ABC):
    """An agent is told the task and what it may know of the plant at reset, then maps observations
    of ``DEAActuator-v0`` to actions.

    Subclasses set ``name`` (the registry key) and may set ``trials`` (the number of earlier
    attempts of the same task on the same plant it needs, as iterative learning control does; the
    leaderboard marks such agents). ``stats`` is reported with the metrics.
    """

    name: str = "agent"
    trials: int = 0

    def __init__(self) -> None:
        self.stats: dict[str, float] = {}

    @abstractmethod
    def reset(self, task: Trajectory, context: AgentContext) -> None:
        """Prepare for an episode of ``task`` (the whole reference, known in advance)."""

    @abstractmethod
    def act(self, obs: np.ndarray) -> np.ndarray:
        """The action for observation ``obs`` (shape ``(1,)``, in ``[-1, 1]``)."""
