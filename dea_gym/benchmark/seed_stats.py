"""Statistics over training seeds for RL agents, whose unit of replication is the training seed.

A seeded agent is registered once per training seed as ``<agent>@seed<k>`` (``ppo@seed0`` ..
``ppo@seed4``); the benchmark evaluates each as its own agent, and :func:`seed_groups` gathers
them back. One model per seed plays every cell, so the cells of a seed are not independent runs:
rliable's stratified bootstrap (seeds resampled within each cell) treats them as if they were, and
with a strong seed effect its intervals are several times too narrow. :func:`over_seeds` instead
scores each seed by its mean over its episodes, takes the interquartile mean (IQM; Agarwal et al.,
NeurIPS 2021, "Deep RL at the Edge of the Statistical Precipice") of the seeds' scores, and
bootstraps whole seeds (their episodes resampled within them). :func:`probability_of_improvement`
is rliable's, over the deterministic feedforward.
"""

from __future__ import annotations

import re
from typing import Any

import numpy as np
from scipy import stats

SEED_MARK = "@seed"
"""Separates an agent's name from its training seed: ``ppo@seed3``."""
CONFIDENCE = 0.95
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


SEED_RESAMPLES = 4_000
"""Resamples of the bootstrap over whole seeds (:func:`over_seeds`; rliable's default is 2,000):
the percentiles' Monte Carlo error is well below the spread over seeds."""


def over_seeds(
    scores: np.ndarray,
    confidence: float = CONFIDENCE,
    resamples: int = SEED_RESAMPLES,
    seed: int = BOOTSTRAP_SEED,
    least: float = -np.inf,
) -> dict[str, Any]:
    """The statistics of one algorithm whose unit of replication is the training seed.

    ``scores`` has one row per seed and one column per evaluation episode (every seed plays the
    same episodes), lower is better. A seed's score is the mean of its row; the headline is the
    IQM of the seeds' scores (with 5 seeds: the mean of the middle 3). Its interval is the hull of

    - the bootstrap over whole seeds: each resample draws as many seeds as there are, with
      replacement, and for each drawn seed as many of its episodes, with replacement, and takes the
      IQM of the drawn seeds' means; the interval is the expanded percentile interval of those IQMs
      (Hesterberg, "What teachers should know about the bootstrap", The American Statistician
      69, 2015): the percentiles at ``Phi(-sqrt(n / (n - 1)) t_{n-1, 1 - alpha/2})`` and its
      complement instead of ``alpha/2``, which with a handful of seeds makes up for the percentile
      interval's narrowness (too narrow by ``sqrt((n - 1) / n)`` and the normal's quantile in
      place of Student's);
    - Student's t interval of the seeds' scores,

    so that neither a bootstrap that sees five values nor a normal model of them understates how
    far another set of seeds could land; ``least`` is the lowest score there can be (0 for an
    e_rms), below which the normal model's interval is cut. ``(nan, nan)`` with fewer than 2 seeds."""
    scores = np.asarray(scores, dtype=float)
    if scores.ndim != 2:
        raise ValueError(f"scores must be seeds x episodes; got shape {scores.shape}")
    n, m = scores.shape
    means = scores.mean(axis=1)
    centre = iqm(means)
    low = high = float("nan")
    if n >= 2:
        alpha = (1.0 - confidence) / 2.0
        level = float(stats.norm.cdf(-np.sqrt(n / (n - 1)) * stats.t.ppf(1.0 - alpha, n - 1)))
        boot = _seed_bootstrap(scores, resamples, seed)
        sem = float(np.std(means, ddof=1) / np.sqrt(n))
        half = float(stats.t.ppf(1.0 - alpha, n - 1)) * sem
        low = min(float(np.quantile(boot, level)), max(float(means.mean()) - half, least))
        high = max(float(np.quantile(boot, 1.0 - level)), float(means.mean()) + half)
    return {
        "seeds": n,
        "episodes": m,
        "iqm": centre,
        "ci_low": low,
        "ci_high": high,
        "mean": float(means.mean()),
        "seed_scores": [float(v) for v in means],
    }


def _seed_bootstrap(scores: np.ndarray, resamples: int, seed: int, chunk: int = 500) -> np.ndarray:
    """The IQMs of ``resamples`` two-level resamples of ``scores`` (:func:`over_seeds`)."""
    rng = np.random.default_rng(seed)
    n, m = scores.shape
    out = np.empty(resamples)
    for start in range(0, resamples, chunk):
        b = min(chunk, resamples - start)
        seeds = rng.integers(0, n, (b, n))
        episodes = rng.integers(0, m, (b, n, m))
        drawn = scores[seeds[..., None], episodes].mean(axis=-1)  # (b, n): each drawn seed's mean
        out[start : start + b] = stats.trim_mean(drawn, 0.25, axis=1)
    return out


def probability_of_improvement(scores: np.ndarray, reference: np.ndarray | None) -> float | None:
    """rliable's probability of improvement (``rliable.metrics.probability_of_improvement``) of an
    algorithm over the reference, lower scores being better: ``scores`` one row per run (a seed;
    one row for an agent of one model) and one column per cell, ``reference`` one score per cell
    (the deterministic feedforward). On each cell, the chance that a run scores lower than the
    reference (a tie counts half), averaged over the cells; ``None`` without a reference."""
    if reference is None:
        return None
    from rliable.metrics import probability_of_improvement as rliable_poi

    return float(rliable_poi(-np.asarray(scores, dtype=float), -np.asarray(reference, dtype=float)[None, :]))
