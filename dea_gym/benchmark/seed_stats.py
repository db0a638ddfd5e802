"""Statistics over training seeds for RL agents: the interquartile mean (IQM) of scores over seeds x
plants with a 95 % stratified bootstrap confidence interval, as Agarwal et al. (NeurIPS 2021,
"Deep RL at the Edge of the Statistical Precipice") recommend and ``rliable`` implements.

A seeded agent is registered once per training seed as ``<agent>@seed<k>`` (``ppo@seed0`` ..
``ppo@seed4``); the benchmark evaluates each as its own agent, and :func:`seed_groups` gathers
them back. For one agent and task the scores form a matrix of seeds (runs) x evaluation plants
(strata, rliable's "tasks"). The IQM is the mean of the middle 50 % of all its entries
(``scipy.stats.trim_mean(scores, 0.25)``, rliable's ``aggregate_iqm``). The interval is
rliable's stratified bootstrap: each resample draws, for every plant independently, as many
seeds as there are, with replacement, and takes the IQM of the resampled matrix; the interval is
the 2.5th and 97.5th percentiles of those IQMs. ``scipy.stats.bootstrap`` computes exactly
this when given one sample per plant (``paired=False`` resamples each sample on its own) and
``method="percentile"``; ``tests/test_seed_stats.py`` checks it against the bootstrap
distribution enumerated by hand.
"""

from __future__ import annotations

import re
from typing import Any

import numpy as np
from scipy import stats

SEED_MARK = "@seed"
"""Separates an agent's name from its training seed: ``ppo@seed3``."""
CONFIDENCE = 0.95
RESAMPLES = 10_000
"""Bootstrap resamples (rliable's default is 2,000 for intervals): the percentiles' Monte Carlo
error is well below the spread over seeds."""
BOOTSTRAP_SEED = 0
"""The bootstrap's generator seed: the same interval from the same scores, every run."""

_SEEDED = re.compile(rf"^(?P<agent>.+){re.escape(SEED_MARK)}(?P<seed>\d+)$")


def split_seed(name: str) -> tuple[str, int] | None:
    """``("ppo", 3)`` for ``"ppo@seed3"``; ``None`` for a name without a seed."""
    match = _SEEDED.match(name)
    return (match["agent"], int(match["seed"])) if match else None


def seed_groups(agents: Any) -> dict[str, dict[int, str]]:
    """Agent -> {seed: registered name} for the seeded names among ``agents``."""
    groups: dict[str, dict[int, str]] = {}
    for name in agents:
        parts = split_seed(name)
        if parts is not None:
            groups.setdefault(parts[0], {})[parts[1]] = name
    return {agent: dict(sorted(seeds.items())) for agent, seeds in groups.items()}


def iqm(scores: np.ndarray) -> float:
    """Interquartile mean of all entries of ``scores``."""
    return float(stats.trim_mean(np.ravel(scores), 0.25))


def _iqm_of_strata(*strata: np.ndarray, axis: int = -1) -> np.ndarray:
    return stats.trim_mean(np.concatenate(strata, axis=axis), 0.25, axis=axis)


def iqm_interval(
    scores: np.ndarray, confidence: float = CONFIDENCE, resamples: int = RESAMPLES, seed: int = BOOTSTRAP_SEED
) -> tuple[float, float]:
    """Stratified bootstrap percentile interval of the IQM of ``scores`` (seeds x strata):
    seeds resampled within each stratum (column). ``(nan, nan)`` with fewer than 2 seeds."""
    scores = np.asarray(scores, dtype=float)
    if scores.ndim != 2 or scores.shape[0] < 2:
        return (float("nan"), float("nan"))
    result = stats.bootstrap(
        [scores[:, j] for j in range(scores.shape[1])],
        _iqm_of_strata,
        n_resamples=resamples,
        vectorized=True,
        paired=False,
        confidence_level=confidence,
        method="percentile",
        rng=np.random.default_rng(seed),
    )
    return float(result.confidence_interval.low), float(result.confidence_interval.high)


def summarize(scores: np.ndarray, seeds: list[int]) -> dict[str, Any]:
    """IQM, its interval, each seed's mean over the strata, and the best and worst seed by it, of
    ``scores`` (one row per seed of ``seeds``; lower is better)."""
    scores = np.asarray(scores, dtype=float)
    means = scores.mean(axis=1)
    low, high = iqm_interval(scores)
    best, worst = int(np.argmin(means)), int(np.argmax(means))
    return {
        "seeds": list(seeds),
        "strata": int(scores.shape[1]),
        "iqm": iqm(scores),
        "ci_low": low,
        "ci_high": high,
        "mean": float(scores.mean()),
        "seed_means": [float(m) for m in means],
        "best_seed": seeds[best],
        "best_seed_mean": float(means[best]),
        "worst_seed": seeds[worst],
        "worst_seed_mean": float(means[worst]),
    }
