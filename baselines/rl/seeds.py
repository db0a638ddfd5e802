"""Seeds of RL training and validation, from the training and validation sets of :mod:`dea_gym.seeds`.

The ``n_envs`` training envs of training seed ``s`` are seeded with ``s * n_envs, ..., (s + 1) *
n_envs - 1`` (:func:`training_env_seeds`), all in :data:`dea_gym.seeds.TRAINING`, so runs of
different seeds never share a sub-env's stream of plants and references; validation uses
:func:`dea_gym.seeds.rl_validation_seeds` (9000 onwards, in :data:`dea_gym.seeds.VALIDATION`).
"""

from __future__ import annotations

from dea_gym.seeds import TRAINING


def training_env_seeds(seed: int, n_envs: int) -> range:
    """The reset seeds of the ``n_envs`` training envs of training seed ``seed``: ``seed * n_envs``
    onwards, which must stay in :data:`dea_gym.seeds.TRAINING` (a ``ValueError`` otherwise)."""
    top = TRAINING.stop // n_envs - 1
    if not isinstance(seed, int) or not 0 <= seed <= top:
        raise ValueError(
            f"seed must be an integer in [0, {top}] with {n_envs} training envs (their seeds seed * {n_envs} .. "
            f"(seed + 1) * {n_envs} - 1 stay in the training seeds 0-{TRAINING.stop - 1}, below the validation "
            f"and test seeds); got {seed!r}"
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
