"""Seeds of training and validation, kept below the benchmark's evaluation plant seeds.

The benchmark evaluates on plant seeds ``>= EVALUATION_SEED_BASE`` (``dea_gym.benchmark.seeds``);
validation uses :func:`validation_seeds` (9000+), and the ``n_envs`` training envs of training seed
``s`` are seeded with ``s * n_envs, ..., (s + 1) * n_envs - 1`` (:func:`training_env_seeds`), all
below them: runs of different seeds never share a sub-env's stream of plants and references.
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


def training_env_seeds(seed: int, n_envs: int) -> range:
    """The reset seeds of the ``n_envs`` training envs of training seed ``seed``: ``seed * n_envs``
    onwards, which must stay below :data:`VALIDATION_SEED_START` (a ``ValueError`` otherwise)."""
    top = VALIDATION_SEED_START // n_envs - 1
    if not isinstance(seed, int) or not 0 <= seed <= top:
        raise ValueError(
            f"seed must be an integer in [0, {top}] with {n_envs} training envs (their seeds seed * {n_envs} .. "
            f"(seed + 1) * {n_envs} - 1 stay below the validation seeds {VALIDATION_SEED_START}+ and the "
            f"evaluation seeds {EVALUATION_SEED_BASE}+); got {seed!r}"
        )
    return range(seed * n_envs, (seed + 1) * n_envs)


def parse_seeds(text: str) -> list[int]:
    """``"0-4"`` -> ``[0, 1, 2, 3, 4]``; ``"0,3,7"`` -> ``[0, 3, 7]`` (the ``--seeds`` option)."""
    seeds: list[int] = []
    try:
        for part in text.split(","):
            first, _, last = part.strip().partition("-")
            seeds += list(range(int(first), int(last or first) + 1))
    except ValueError:
        raise ValueError(f"seeds must be a range 'A-B' or a comma list of integers >= 0; got {text!r}") from None
    if not seeds or len(set(seeds)) != len(seeds) or min(seeds) < 0:
        raise ValueError(f"seeds must be a range 'A-B' or a comma list of distinct integers >= 0; got {text!r}")
    return seeds
