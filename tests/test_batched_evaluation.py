"""Batched evaluation (``run_episodes``, the benchmark's groups of cells) gives the numbers of
one-episode runs (``run_episode``): the same metrics and traces, bit for bit, on a sample of cells
covering every kind of batch (lockstep copies of a classical agent, one forward pass of a plain and
of a residual policy), the calibrated and the randomised plants, and episodes that end early."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pytest

from dea_gym.agents import make_agent
from dea_gym.agents.base import Agent
from dea_gym.agents.batch import Lockstep, agent_batch
from dea_gym.benchmark.grid import BenchmarkSpec, cell_groups
from dea_gym.evaluation import run_episode, run_episodes

SERIES = ("t", "x", "x_meas", "x_ref", "voltage")


def same_metrics(a: dict, b: dict) -> bool:
    return a.keys() == b.keys() and all(
        a[k] == b[k] or (isinstance(a[k], float) and math.isnan(a[k]) and math.isnan(b[k])) for k in a
    )


def assert_batched_equals_one_by_one(
    agent: str | Callable[[], Agent],
    task: str | list[str],
    profile: str,
    seeds: list[int],
    randomize: bool | list[bool],
) -> list:
    """``agent``: a name or a factory of agents; ``task`` and ``randomize`` each one for all the
    episodes, or one per seed."""
    new_agent = (lambda: make_agent(agent)) if isinstance(agent, str) else agent
    _, batch = agent_batch(new_agent, len(seeds))
    together = run_episodes(batch, task, plant=profile, seeds=seeds, randomize=randomize)
    tasks = task if isinstance(task, list) else [task] * len(seeds)
    randomizes = randomize if isinstance(randomize, list) else [randomize] * len(seeds)
    for task_i, randomize_i, seed, episode in zip(tasks, randomizes, seeds, together, strict=True):
        alone = run_episode(new_agent(), task_i, plant=profile, seed=seed, randomize=randomize_i)
        assert same_metrics(alone.metrics, episode.metrics), (agent, task, profile, seed)
        assert alone.failure == episode.failure
        for name in SERIES:
            np.testing.assert_array_equal(getattr(alone, name), getattr(episode, name), err_msg=f"{agent} {name}")
    return together


@pytest.mark.parametrize(
    ("agent", "task", "profile"),
    [("feedforward", "sine-5hz", "twin-offset"), ("pid", "sine-5hz", "twin-creep")],
)
def test_a_classical_agent_in_lockstep_gives_the_one_episode_numbers(agent, task, profile):
    assert_batched_equals_one_by_one(agent, task, profile, [10001, 10002, 10003], randomize=True)
    assert_batched_equals_one_by_one(agent, task, profile, [10000], randomize=False)


def test_episodes_on_tasks_of_different_lengths_play_together_each_to_its_own_end():
    """A 2 s sine, an 8 s stair and a 5 s triangle in one batch, each its own one-episode numbers."""
    episodes = assert_batched_equals_one_by_one(
        "feedforward", ["sine-5hz", "stair", "triangle-1"], "twin", [10001, 10002, 10003], randomize=True
    )
    assert len({len(e.t) for e in episodes}) == 3


@pytest.mark.parametrize("agent", ["pid", "residual-ppo@seed0"])
def test_the_calibrated_plant_and_randomised_ones_play_together(agent):
    """Two episodes of the calibrated instance (seeds 10000 and 20000: the same plant, each its own
    noise) between randomised plants in one batch, each its one-episode numbers."""
    if "@" in agent:
        pytest.importorskip("torch")
    seeds, randomize = [10000, 10001, 20000, 10002], [False, True, False, True]
    episodes = assert_batched_equals_one_by_one(
        agent, ["stair", "sine-5hz", "stair", "stair"], "twin", seeds, randomize
    )
    assert episodes[0].metrics["e_rms"] != episodes[2].metrics["e_rms"]


@pytest.mark.parametrize("agent", ["residual-ppo@seed0", "td3@seed1"])
def test_one_forward_pass_for_every_episode_gives_the_one_episode_numbers(agent):
    pytest.importorskip("torch")
    _, batch = agent_batch(lambda: make_agent(agent), 3)
    assert not isinstance(batch, Lockstep)  # the policy's own batch: one forward pass a period
    assert_batched_equals_one_by_one(agent, "sine-5hz", "twin", [10001, 10002, 10003], randomize=True)
    assert_batched_equals_one_by_one(agent, ["stair", "sine-0.5hz"], "twin-creep", [10000, 10000], randomize=False)


class FullVoltage(Agent):
    """The highest voltage throughout: a randomised twin with a weak membrane breaks down within a
    few periods, a stronger one holds."""

    name = "full-voltage"

    def reset(self, task, context) -> None:
        pass

    def act(self, obs: np.ndarray) -> np.ndarray:
        return np.ones(1)


def test_episodes_that_end_early_stop_there_and_leave_the_others_running():
    """At full voltage the twin's randomised plant 10004 breaks down on the stair, 10001 and 10002
    do not: a batch of the three gives each its own end."""
    together = assert_batched_equals_one_by_one(FullVoltage, "stair", "twin", [10004, 10001, 10002], randomize=True)
    assert [e.failure for e in together] == ["breakdown", None, None]
    assert len(together[0].t) < len(together[2].t)


def test_a_batch_plays_one_reference():
    _, batch = agent_batch(lambda: make_agent("feedforward"), 2)
    with pytest.raises(ValueError, match="not 'train'"):
        run_episodes(batch, "train", plant="twin", seeds=[1, 2])


def test_the_benchmark_groups_cells_of_one_agent_and_profile():
    spec = BenchmarkSpec(
        agents=("feedforward", "pid"), tasks=("sine-5hz", "stair"), plants=3, profiles=("twin", "twin-creep")
    )
    groups = cell_groups(spec.cells())
    assert sorted(c.key for g in groups for c in g) == sorted(c.key for c in spec.cells())  # every cell once
    assert len(groups) == 2 * 2  # agents x profiles
    for group in groups:
        assert len({(c.agent, c.profile, c.dt) for c in group}) == 1
        assert {c.task for c in group} == {"sine-5hz", "stair"}
        assert {c.randomize for c in group} == {False, True}
    assert [len(g) for g in groups] == [8] * 4
