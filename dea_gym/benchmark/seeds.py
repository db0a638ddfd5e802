"""The seed scheme that keeps evaluation plants apart from training plants.

Evaluation plant ``i`` of the benchmark (``i = 0`` the calibrated instance, ``i = 1..N`` the
held-out randomised instances) is reset with seed ``EVALUATION_SEED_BASE + i``: 10 000, 10 001, ...
Training (plant randomisation, references, sensor noise, policy initialisation) must use seeds
below ``EVALUATION_SEED_BASE`` (``baselines.rl.seeds`` checks its seeds against it), so training
never sees an evaluation plant.
"""

from __future__ import annotations

EVALUATION_SEED_BASE = 10_000
"""Seed of evaluation plant 0; plant ``i`` uses ``EVALUATION_SEED_BASE + i``."""

MAX_EVALUATION_PLANTS = 10_000
"""Upper bound on the number of randomised evaluation plants (seeds stay below 20 000)."""


def evaluation_seed(index: int) -> int:
    """Reset seed of evaluation plant ``index`` (0: the calibrated instance)."""
    if not 0 <= index <= MAX_EVALUATION_PLANTS:
        raise ValueError(f"evaluation plant index must be in [0, {MAX_EVALUATION_PLANTS}]; got {index!r}")
    return EVALUATION_SEED_BASE + index
