"""The agent boundary: the :class:`Agent` interface, what an agent gets before an episode
(:class:`AgentContext`) and what it declares it knows (:class:`Knowledge`).

An agent never sees the plant it controls. Its context carries the control period, the amplifier's
range and the paper's identified model, and ``run_open_loop``: a function that runs open-loop
experiments on a fresh copy of the plant instance and returns only what the sensor saw. The plant
lives in that function's closure, which no attribute, field or ``repr`` of the context exposes.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, replace
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from dea_gym.envs.dea_actuator import voltage_to_action
from dea_gym.hardware import V_MAX
from dea_gym.physics.params import PAPER, MembraneParams
from dea_gym.plant import PlantConfig
from dea_gym.plant import run_open_loop as simulate_open_loop
from dea_gym.sysid import Record
from dea_gym.tasks import Trajectory

if TYPE_CHECKING:
    from dea_gym.agents.batch import AgentBatch

NOT_DECLARED = "not declared"
"""What :class:`Knowledge` says of what an agent did not declare."""

MODELS = ("none", "paper Eq. (1)", "identified")
"""The plant models an agent may declare it is built on: none (a model-free agent), Eq. (1) with
the paper's identified parameters (``AgentContext.model``), or a model it identifies itself on the
evaluation plant through ``run_open_loop``."""


@dataclass(frozen=True)
class Knowledge:
    """What an agent knows of the plant and the reference beyond its observations, as the
    leaderboard reports it. Agents declare it as a class attribute, ``knowledge = Knowledge(...)``;
    the default, :data:`NOT_DECLARED` throughout, is what a user's agent gets until it declares.

    The seconds of open-loop experiments on the evaluation plant and the trials (``Agent.trials``)
    are not declared here: the benchmark measures the first and reads the second from the agent.
    """

    model: str = NOT_DECLARED
    """The plant model it is built on: one of :data:`MODELS`."""
    identified: str = ""
    """What it identifies on the evaluation plant through ``run_open_loop``, with the model family
    it fits (e.g. ``"integer sensor latency"``); required if ``model`` is ``"identified"``."""
    simulator_family: bool = False
    """Whether the identified model family is the simulator's own (the twin is built from it, so the
    identification can be exact): the leaderboard flags it."""
    preview: bool | None = None
    """Whether it reads the reference ahead of the present (``None``: not declared)."""

    def __post_init__(self) -> None:
        if self.model != NOT_DECLARED and self.model not in MODELS:
            raise ValueError(f"Knowledge.model must be one of {list(MODELS)}; got {self.model!r}")
        if not isinstance(self.identified, str):
            raise ValueError(
                f"Knowledge.identified must be a string (the identified model family); got {self.identified!r}"
            )
        if self.model == "identified" and not self.identified:
            raise ValueError(
                "Knowledge.identified must state the identified model family when Knowledge.model is 'identified'"
            )
        if not isinstance(self.simulator_family, bool):
            raise ValueError(f"Knowledge.simulator_family must be True or False; got {self.simulator_family!r}")
        if self.simulator_family and not self.identified:
            raise ValueError(
                "Knowledge.simulator_family may be True only when Knowledge.identified states the identified family"
            )
        if self.preview is not None and not isinstance(self.preview, bool):
            raise ValueError(f"Knowledge.preview must be True, False or None (not declared); got {self.preview!r}")

    def as_dict(self) -> dict[str, Any]:
        """The declaration as plain JSON values (stored with every benchmark cell)."""
        return asdict(self)


class ExperimentLog:
    """The open-loop experiments an agent ran through its context: how many (:attr:`count`) and
    their simulated time in all (:attr:`seconds`). Read-only: only ``run_open_loop`` records."""

    def __init__(self) -> None:
        self._count = 0
        self._seconds = 0.0

    @property
    def count(self) -> int:
        """Experiments run."""
        return self._count

    @property
    def seconds(self) -> float:
        """Their simulated time in all, s."""
        return self._seconds

    def _record(self, seconds: float) -> int:
        """Count an experiment of ``seconds``; return its number (1, 2, ...)."""
        self._count += 1
        self._seconds += seconds
        return self._count


def _no_plant(voltages: ArrayLike) -> Record:
    """``run_open_loop`` of a context made without a plant."""
    raise ValueError("run_open_loop needs a plant: make the context with AgentContext.for_plant(config, dt, seed)")


@dataclass(frozen=True)
class AgentContext:
    """What an agent may know and do before an episode: the control period ``dt`` (s), the
    amplifier's range ``v_max`` (V), the paper's identified model ``model``, and open-loop
    experiments on the plant instance it will control. Never the instance itself.

    ``run_open_loop(voltages)`` applies one voltage (V) per control period to a fresh copy of the
    episode's plant instance (at rest, its own sensor noise) and returns the :class:`Record` of
    what the sensor saw: the identification signals of ``dea_gym.tasks.identification`` or, for
    agents that declare ``trials``, earlier attempts at the task. ``experiments`` counts them and
    adds up their simulated time, which the leaderboard reports. Make a context for a plant with
    :meth:`for_plant`; a context made without one refuses experiments.
    """

    dt: float
    model: MembraneParams = PAPER
    v_max: float = V_MAX
    run_open_loop: Callable[[ArrayLike], Record] = field(default=_no_plant, repr=False, compare=False)
    experiments: ExperimentLog = field(default_factory=ExperimentLog, repr=False, compare=False)

    @classmethod
    def for_plant(
        cls, config: PlantConfig, dt: float, seed: int = 0, model: MembraneParams = PAPER, v_max: float = V_MAX
    ) -> AgentContext:
        """A context whose ``run_open_loop`` runs on ``config`` without its disturbance (the
        experiments come before the episode it happens in), experiment ``j`` (1, 2, ...) with the
        sensor noise of the generator seeded ``[seed, 1000003, j]``."""
        log = ExperimentLog()
        config = replace(config, disturbance=None)

        def run_open_loop(voltages: ArrayLike) -> Record:
            """Run ``voltages`` (V, one per control period) open loop on a fresh copy of the plant
            instance and return what the sensor saw."""
            volts = np.asarray(voltages, dtype=float)
            if volts.ndim != 1 or not np.all(np.isfinite(volts)):
                raise ValueError("run_open_loop: voltages must be a finite 1-D array (V per control period)")
            number = log._record(len(volts) * dt)
            response = simulate_open_loop(config, volts, dt, np.random.default_rng([seed, 1_000_003, number]))
            return Record(t=response.t, voltage=volts, x=response.x_meas)

        return cls(dt=dt, model=model, v_max=v_max, run_open_loop=run_open_loop, experiments=log)

    def voltage_to_action(self, voltage: float) -> float:
        """The env's action for a voltage (V), clipped to ``[-1, 1]``."""
        return float(voltage_to_action(voltage, self.v_max))


class Agent(ABC):
    """An agent is told the task and what it may know of the plant at reset, then maps observations
    of ``DEAActuator-v0`` to actions.

    Subclasses set ``name`` (a short label; the benchmark names an agent by how it was asked for),
    ``knowledge`` (what they know, :class:`Knowledge`), ``summary`` and ``feedback`` (what the
    agents table of the docs says of them) and, if they need earlier attempts of the same task on
    the same plant (as iterative learning control does), ``trials``: how many (the leaderboard
    marks such agents). ``stats`` is reported with the metrics.
    """

    name: str = "agent"
    trials: int = 0
    knowledge: Knowledge = Knowledge()
    summary: str = ""
    """What it is, in a sentence (Markdown): the agents table's "what it is"."""
    feedback: bool | None = None
    """Whether it acts on the sensor's readings during the episode (``None``: not declared)."""

    def __init__(self) -> None:
        self.stats: dict[str, float] = {}

    @abstractmethod
    def reset(self, task: Trajectory, context: AgentContext) -> None:
        """Prepare for an episode of ``task`` (the whole reference, known in advance).

        Args:
            task: the reference of the episode.
            context: what the agent may know and do before it (:class:`AgentContext`).
        """

    def batch(self, n: int) -> AgentBatch | None:
        """A batch that acts for ``n`` episodes (each on its task) in one call per period
        (:class:`~dea_gym.agents.batch.AgentBatch`), with the actions this agent would take in each,
        or ``None`` (the default: the benchmark then plays ``n`` copies of the agent in lockstep)."""
        return None

    @abstractmethod
    def act(self, obs: np.ndarray) -> np.ndarray:
        """The action for observation ``obs``.

        Args:
            obs: the env's observation, shape ``(10,)``.

        Returns:
            The action, shape ``(1,)``, in ``[-1, 1]``.
        """
