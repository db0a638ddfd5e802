"""The three disjoint sets of reset seeds: training, validation and test.

An episode is an env reset with one seed, which fixes the draw of a randomised plant, the
reference of a training episode and the sensor's noise. Every seed dea-gym uses falls in one of
three sets, which never meet:

- **training**, :data:`TRAINING` (0-8999): what training touches. RL's training envs
  (:func:`baselines.rl.seeds.training_env_seeds`) and the PID gains' tuning episodes
  (``baselines.tune_pid``, 8000 onwards).
- **validation**, :data:`VALIDATION` (9000-19999): what choices are made on. RL's validation
  episodes, which pick each run's checkpoint (training-distribution references, 9000-9099:
  :func:`rl_validation_seeds`), and the *selection grid*: the paper tasks on the benchmark's plant
  profiles with the seeds of :func:`selection_seed` (10000 onwards), on which features, training
  plants and settings are compared (``scripts/rank_run.py``). They were the leaderboard's seeds
  until its protocol v2, and earlier runs were selected on them: they are validation now.
- **test**, seeds from :data:`TEST_SEED_START` (20000) on: the leaderboard's episodes only, one seed
  per episode, :func:`test_seed`, a hash of what the episode is (profile, task, plant and noise
  realisation). Every test episode thus draws its own plant and sensor noise; no two profiles or
  tasks share a draw; no earlier run used one.

Training and selection code takes its seeds from the first two sets only (a test checks that none
of it can reach a test seed).
"""

from __future__ import annotations

import hashlib

from dea_gym.physics.params import check_integer

TRAINING = range(0, 9_000)
"""Seeds of training."""
VALIDATION = range(9_000, 20_000)
"""Seeds of validation: checkpoints and selection."""
TEST_SEED_START = 20_000
"""The first test seed; every seed from here on is a test seed."""
TEST_SEED_SPAN = 2**48
"""Test seeds lie in ``[TEST_SEED_START, TEST_SEED_START + TEST_SEED_SPAN)``."""

RL_VALIDATION_START = 9_000
"""First RL validation seed: validation episode ``i`` draws its reference and plant from seed ``9000 + i``."""
MAX_RL_VALIDATION = 100
"""Most RL validation episodes (seeds 9000-9099)."""
SELECTION_SEED_START = 10_000
"""Seed of the selection grid's calibrated plant (its plant ``i``: ``10000 + i``)."""
MAX_PLANTS = 999
"""Most randomised plants of a grid, per profile and task."""
MAX_REALISATIONS = 9
"""Most noise realisations of a grid's calibrated instance."""
SPLITS = ("test", "validation")
"""What a benchmark grid may run on: the test set (the leaderboard) or the selection grid."""


def rl_validation_seeds(n: int) -> list[int]:
    """The seeds of ``n`` RL validation episodes (the same for every run, so scores compare)."""
    if not 1 <= n <= MAX_RL_VALIDATION:
        raise ValueError(f"validation episodes must be in [1, {MAX_RL_VALIDATION}]; got {n!r}")
    return list(range(RL_VALIDATION_START, RL_VALIDATION_START + n))


def _check(plant: int, realisation: int) -> None:
    check_integer("plant index", plant, 0, MAX_PLANTS)
    check_integer("noise realisation", realisation, 0, MAX_REALISATIONS - 1)


def selection_seed(plant: int, realisation: int = 0) -> int:
    """The selection grid's seed of plant ``plant`` (0: the calibrated instance) and noise
    realisation ``realisation``: ``10000 + 1000 realisation + plant``, the same on every profile and
    task (as the leaderboard's seeds were before protocol v2), always in :data:`VALIDATION`."""
    _check(plant, realisation)
    return SELECTION_SEED_START + 1_000 * realisation + plant


def test_seed(profile: str, task: str, plant: int, realisation: int = 0) -> int:
    """The test seed of the episode of ``task`` on plant ``plant`` of ``profile`` (0: its calibrated
    instance, ``i > 0``: its ``i``-th randomised draw) in noise realisation ``realisation``: from the
    sha256 of the four, in ``[TEST_SEED_START, TEST_SEED_START + TEST_SEED_SPAN)``."""
    _check(plant, realisation)
    digest = hashlib.sha256(f"dea-gym test episode\0{profile}\0{task}\0{plant}\0{realisation}".encode()).digest()
    return TEST_SEED_START + int.from_bytes(digest[:8], "big") % TEST_SEED_SPAN


def episode_seed(split: str, profile: str, task: str, plant: int, realisation: int = 0) -> int:
    """The seed of an episode of the grid of ``split`` (one of :data:`SPLITS`)."""
    if split == "test":
        return test_seed(profile, task, plant, realisation)
    if split == "validation":
        return selection_seed(plant, realisation)
    raise ValueError(f"split must be one of {list(SPLITS)}; got {split!r}")
