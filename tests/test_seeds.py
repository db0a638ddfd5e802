"""The three seed sets (``dea_gym.seeds``): disjoint; the test set as the protocol defines it; and
no training or selection code that can reach a test seed."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

from baselines.rl.seeds import training_env_seeds
from baselines.tune_pid import TUNING_SEED_START
from dea_gym.benchmark.grid import BenchmarkSpec, track_plants, track_profiles, track_realisations
from dea_gym.envs.dea_actuator import DEAActuatorEnv
from dea_gym.seeds import (
    MAX_PLANTS,
    MAX_REALISATIONS,
    MAX_RL_VALIDATION,
    TEST_SEED_START,
    TRAINING,
    VALIDATION,
    rl_validation_seeds,
    selection_seed,
)
from dea_gym.seeds import test_seed as seed_of_test_episode  # (a name pytest does not collect)

ROOT = Path(__file__).resolve().parent.parent
IN_DISTRIBUTION = BenchmarkSpec(
    agents=("feedforward",),
    tasks="all",
    plants=track_plants("in-distribution"),
    profiles=track_profiles("in-distribution"),
    realisations=track_realisations("in-distribution"),
)


def test_training_validation_and_test_seeds_are_disjoint_and_in_that_order():
    assert TRAINING.start == 0 and TRAINING.stop <= VALIDATION.start and VALIDATION.stop <= TEST_SEED_START
    assert TEST_SEED_START >= 20_000


def test_every_seed_training_and_selection_use_is_a_training_or_validation_seed():
    for n_envs in (1, 4, 16, 64, 1024):
        top = TRAINING.stop // n_envs - 1
        assert set(training_env_seeds(0, n_envs)) | set(training_env_seeds(top, n_envs)) <= set(TRAINING)
        with pytest.raises(ValueError, match="training seeds"):
            training_env_seeds(top + 1, n_envs)
    assert set(rl_validation_seeds(MAX_RL_VALIDATION)) <= set(VALIDATION)
    assert selection_seed(0) == 10_000 and selection_seed(MAX_PLANTS, MAX_REALISATIONS - 1) in VALIDATION
    assert TUNING_SEED_START in TRAINING
    selection = BenchmarkSpec(agents=("feedforward",), tasks="all", plants=3, profiles="twin", split="validation")
    assert all(c.seed in VALIDATION for c in selection.cells())


def test_the_in_distribution_test_set_is_234_episodes_each_its_own_seed():
    """Per twin and task: the calibrated instance three times (its own noise each time) and ten
    randomised plants; 3 x 6 x 13 = 234 episodes an agent, every seed a test seed, none repeated."""
    cells = IN_DISTRIBUTION.cells()
    assert len(cells) == 234 == len(IN_DISTRIBUTION.tasks) * len(IN_DISTRIBUTION.episodes())
    seeds = [c.seed for c in cells]
    assert len(set(seeds)) == len(seeds) and min(seeds) >= TEST_SEED_START
    calibrated = [c for c in cells if not c.randomize]
    assert len(calibrated) == 3 * 6 * 3 and {c.realisation for c in calibrated} == {0, 1, 2}


def test_randomised_test_plants_are_drawn_independently_for_each_twin():
    """Plant ``i`` of a task draws other factors on each twin (until protocol v2 the same seed gave
    every twin the same factors)."""
    masses = {}
    for profile in IN_DISTRIBUTION.profiles:
        env = DEAActuatorEnv(task="triangle-1", plant=profile, randomize=True)
        env.reset(seed=seed_of_test_episode(profile, "triangle-1", 1))
        masses[profile] = (
            env.plant.config.membrane.M / DEAActuatorEnv(task="triangle-1", plant=profile).plant.config.membrane.M
        )
    assert len(set(masses.values())) == len(masses), masses


def test_the_test_set_has_a_definition_hash_that_moves_with_it():
    spec = IN_DISTRIBUTION
    again = BenchmarkSpec(agents=("pid",), tasks="all", plants=10, profiles=spec.profiles, realisations=3)
    assert spec.episodes_sha256() == again.episodes_sha256()  # the agents are not part of it
    fewer = BenchmarkSpec(agents=("feedforward",), tasks="all", plants=9, profiles=spec.profiles, realisations=3)
    assert fewer.episodes_sha256() != spec.episodes_sha256()
    selection = BenchmarkSpec(
        agents=("feedforward",), tasks="all", plants=10, profiles=spec.profiles, realisations=3, split="validation"
    )
    assert selection.episodes_sha256() != spec.episodes_sha256()


TEST_SET_NAMES = {"test_seed", "episode_seed", "TEST_SEED_START", "TEST_SEED_SPAN"}
"""What reaches a test seed: a test seed's function, or a grid on the test set."""
TRAINING_AND_SELECTION = [
    *sorted((ROOT / "baselines").rglob("*.py")),
    ROOT / "scripts" / "rank_run.py",
    ROOT / "scripts" / "calibrate_twin.py",
]


@pytest.mark.parametrize("path", TRAINING_AND_SELECTION, ids=lambda p: str(p.relative_to(ROOT)))
def test_no_training_or_selection_code_can_reach_a_test_seed(path):
    """No module of ``baselines`` (agents, training, validation, PID tuning) nor the selection
    script names a test seed's function, and every benchmark grid they make is on the validation set."""
    tree = ast.parse(path.read_text())
    for node in ast.walk(tree):
        names = {alias.name for alias in node.names} if isinstance(node, ast.ImportFrom) else set()
        names |= {node.id} if isinstance(node, ast.Name) else set()
        names |= {node.attr} if isinstance(node, ast.Attribute) else set()
        assert not names & TEST_SET_NAMES, f"{path}:{node.lineno}: reaches the test set ({names & TEST_SET_NAMES})"
        if isinstance(node, ast.Call) and getattr(node.func, "id", getattr(node.func, "attr", None)) == "BenchmarkSpec":
            split = {k.arg: k.value for k in node.keywords}.get("split")
            assert isinstance(split, ast.Constant) and split.value == "validation", (
                f"{path}:{node.lineno}: a grid of training or selection code must be split='validation'"
            )
