"""The agent boundary: an agent's context runs experiments on the hidden plant but does not hand it out."""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest

from baselines import Feedforward
from baselines.base import Agent as BaselinesAgent
from dea_gym.agents import Agent, AgentContext, Knowledge
from dea_gym.evaluation import run_episode
from dea_gym.hardware import DAC, Amplifier, Sensor
from dea_gym.physics import PAPER
from dea_gym.physics.params import MembraneParams
from dea_gym.plant import Plant, PlantConfig
from dea_gym.tasks import Sinusoid

HIDDEN = PlantConfig(
    membrane=PAPER.replace(mu=1.1 * PAPER.mu, M=1.2 * PAPER.M),
    amplifier=Amplifier(bandwidth=300.0),
    sensor=Sensor(noise=1e-6),
)
"""A plant instance the paper's model gets wrong: what an agent must not be able to read."""
PLANT_TYPES = (PlantConfig, Plant, Amplifier, Sensor, DAC)
SHORT = Sinusoid(duration=0.05, mean=40e-6, amplitude=40e-6, frequency=5.0)


def _public_routes(obj: Any) -> Iterator[Any]:
    """What one step along the obvious routes reaches from ``obj``: dataclass fields, ``vars()``,
    public attributes, and a callable's ``__dict__``, ``__self__``, ``__func__``, ``__wrapped__``,
    defaults and code constants (not ``__closure__`` or ``__globals__``: that is digging)."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        yield from (getattr(obj, f.name) for f in dataclasses.fields(obj))
    if hasattr(obj, "__dict__") and not isinstance(obj, type):
        yield from vars(obj).values()
    if isinstance(obj, (list, tuple, set, frozenset)):
        yield from obj
    if isinstance(obj, dict):
        yield from obj.values()
    if isinstance(obj, (str, bytes, int, float, bool, np.ndarray, type)) or obj is None:
        return
    for name in dir(obj):
        if not name.startswith("_"):
            try:
                yield getattr(obj, name)
            except AttributeError:
                pass
    if callable(obj):
        for name in ("__self__", "__func__", "__wrapped__", "__defaults__", "__kwdefaults__"):
            if hasattr(obj, name):
                yield getattr(obj, name)
        code = getattr(obj, "__code__", None)
        if code is not None:
            yield from code.co_consts


def reachable(root: Any, step=_public_routes, depth: int = 6) -> list[Any]:
    """Every object ``step`` reaches from ``root`` within ``depth`` steps."""
    seen: dict[int, Any] = {}
    frontier = [root]
    for _ in range(depth):
        nxt = []
        for obj in frontier:
            for child in step(obj):
                if id(child) not in seen:
                    seen[id(child)] = child
                    nxt.append(child)
        frontier = nxt
    return list(seen.values())


def leaks(objects: list[Any], model: MembraneParams) -> list[Any]:
    """The plant's parts among ``objects``: its config and hardware, or any membrane that is not the
    paper's model the context gives."""
    return [o for o in objects if isinstance(o, PLANT_TYPES) or (isinstance(o, MembraneParams) and o is not model)]


def test_the_walk_finds_a_plant_where_one_is_exposed():
    """(The check below can fail: the walk finds a plant behind an attribute, a field, a bound
    method or a callable's attributes.)"""

    class Holder:
        def __init__(self) -> None:
            self.plant = HIDDEN

        def method(self) -> None: ...

    def wrapped() -> None: ...

    wrapped.__wrapped__ = SimpleNamespace(config=HIDDEN)
    for exposed in (
        SimpleNamespace(x=HIDDEN),
        {"a": [HIDDEN]},
        Holder().method,
        wrapped,
        AgentContext(dt=1e-3, model=HIDDEN.membrane),
    ):
        assert leaks(reachable(exposed), PAPER), exposed


def test_the_hidden_plant_is_not_reachable_from_the_context():
    context = AgentContext.for_plant(HIDDEN, dt=1e-3, seed=4)
    assert leaks(reachable(context), context.model) == []
    assert {f.name for f in dataclasses.fields(context)} == {"dt", "model", "v_max", "run_open_loop", "experiments"}
    assert context.model is PAPER
    text = repr(context) + repr(context.run_open_loop) + repr(vars(context))
    assert "PlantConfig" not in text and "Sensor" not in text and repr(HIDDEN.membrane.mu) not in text
    # what is left is Python's own introspection of a closure: no public or documented route
    cells = [c.cell_contents for c in context.run_open_loop.__closure__]
    assert HIDDEN in cells


def test_an_agent_in_an_episode_finds_no_plant_in_its_context():
    class Snoop(Feedforward):
        def reset(self, task, context):
            self.found = leaks(reachable(context), context.model)
            self.record = context.run_open_loop(np.full(20, 2000.0))
            super().reset(task, context)

    agent = Snoop()
    episode = run_episode(agent, SHORT, plant=HIDDEN, seed=2)
    assert agent.found == []
    assert sorted(vars(agent.record)) == ["source", "t", "voltage", "x"]  # what the sensor saw, no more
    assert episode.metrics["experiment_s"] == pytest.approx(0.02)


def test_open_loop_experiments_are_counted_and_the_count_is_read_only():
    context = AgentContext.for_plant(HIDDEN, dt=1e-3, seed=0)
    first = context.run_open_loop(np.full(30, 3000.0))
    second = context.run_open_loop(np.full(30, 3000.0))
    assert (context.experiments.count, context.experiments.seconds) == (2, pytest.approx(0.06))
    assert not np.array_equal(first.x, second.x), "each experiment draws its own sensor noise"
    again = AgentContext.for_plant(HIDDEN, dt=1e-3, seed=0).run_open_loop(np.full(30, 3000.0))
    np.testing.assert_array_equal(again.x, first.x)
    with pytest.raises(AttributeError):
        context.experiments.seconds = 0.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        context.run_open_loop = None


def test_a_context_without_a_plant_refuses_experiments():
    with pytest.raises(ValueError, match=r"run_open_loop needs a plant: make the context with AgentContext.for_plant"):
        AgentContext(dt=1e-3).run_open_loop(np.zeros(5))
    with pytest.raises(ValueError, match="voltages must be a finite 1-D array"):
        AgentContext.for_plant(HIDDEN, dt=1e-3).run_open_loop([[1.0, 2.0]])


def test_agent_lives_in_dea_gym_and_baselines_keeps_the_name():
    assert BaselinesAgent is Agent and issubclass(Feedforward, Agent)
    assert (
        Agent.knowledge == Knowledge() and Agent.knowledge.model == "not declared" and Agent.knowledge.preview is None
    )


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (
            {"model": "Eq. 1"},
            r"Knowledge.model must be one of \['none', 'paper Eq. \(1\)', 'identified'\]; got 'Eq. 1'",
        ),
        (
            {"model": "identified"},
            "Knowledge.identified must state the identified model family when Knowledge.model is 'identified'",
        ),
        ({"identified": 3}, "Knowledge.identified must be a string"),
        ({"simulator_family": 1}, "Knowledge.simulator_family must be True or False; got 1"),
        ({"simulator_family": True}, "Knowledge.simulator_family may be True only when Knowledge.identified states"),
        ({"preview": "yes"}, r"Knowledge.preview must be True, False or None \(not declared\); got 'yes'"),
    ],
)
def test_knowledge_is_validated(kwargs, message):
    with pytest.raises(ValueError, match=message):
        Knowledge(**kwargs)


def test_no_module_of_dea_gym_imports_baselines() -> None:
    """The layering: dea_gym finds the built-in agents and the SB3 commands through its entry-point
    groups, so no module of it imports ``baselines`` (a scan of every import statement)."""
    import ast
    from pathlib import Path

    import dea_gym

    offenders = []
    for path in sorted(Path(dea_gym.__file__).parent.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
            names = (
                [a.name for a in node.names]
                if isinstance(node, ast.Import)
                else [node.module or ""]
                if isinstance(node, ast.ImportFrom) and node.level == 0
                else []
            )
            offenders += [f"{path.name}:{node.lineno} {n}" for n in names if n.partition(".")[0] == "baselines"]
    assert offenders == []


def test_the_built_in_agents_come_from_the_entry_point_group() -> None:
    """``baselines.AGENTS`` reaches the registry through dea-gym's own entry point, and nothing else
    is built in."""
    import baselines
    from dea_gym.agents.registry import builtin_agents, builtin_packages

    assert builtin_agents() == baselines.AGENTS
    assert builtin_packages() == ["baselines"]
