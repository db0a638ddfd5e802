"""Seeds of training and validation, kept below the benchmark's evaluation plant seeds.

The benchmark evaluates on plant seeds ``>= EVALUATION_SEED_BASE`` (``dea_gym.benchmark.seeds``);
training envs are seeded with ``seed, seed + 1, ..., seed + n_envs - 1`` and validation uses
:func:`validation_seeds`, all below it.
"""

from __future__ import annotations

from dea_gym.benchmark.seeds import EVALUATION_SEED_BASE
VALIDATION_SEED_START = 9_000
"""First validation seed: validation episode ``i`` draws its reference and plant from seed ``9000 + i``."""
MAX_VALIDATION_EPISODES = 100
"""Most validation episodes (seeds 9000-9099)."""


def validation_seeds(n: int) -> list[int]:
    """The seeds of ``n`` validation episodes (the same for every run, so scores compare)."""
    if not 1 <= n <= MAX_VALIDATION_EPISODES:
        raise ValueError(f"validation episodes must be in [1, {MAX_VALIDATION_EPISODES}]; got {n!r}")
    return list(range(VALIDATION_SEED_START, VALIDATION_SEED_START + n))


def check_training_seed(seed: int, n_envs: int) -> None:
    """Training env seeds ``seed .. seed + n_envs - 1`` must lie in ``[0, VALIDATION_SEED_START)``."""
    if not 0 <= seed <= VALIDATION_SEED_START - n_envs:
        raise ValueError(
            f"seed must be in [0, {VALIDATION_SEED_START - n_envs}] (training seeds stay below the validation "
            f"seeds {VALIDATION_SEED_START}+ and the evaluation seeds {EVALUATION_SEED_BASE}+); got {seed!r}"
        )
