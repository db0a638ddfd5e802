"""Statistics whose unit is the training seed: the IQM over seeds, its interval over whole seeds, and
rliable's probability of improvement, against hand computations and synthetic data."""

import numpy as np
import pytest
from scipy import stats

from dea_gym.benchmark.seed_stats import iqm, over_seeds, probability_of_improvement, seed_groups, split_seed


def _synthetic(rng: np.random.Generator, seeds: int = 5, episodes: int = 40) -> np.ndarray:
    """Scores of ``seeds`` training seeds on the same ``episodes``: a strong seed effect (sd 1, as
    large as the episodes' own spread) around a true centre of 5."""
    return 5.0 + rng.normal(0.0, 1.0, (seeds, 1)) + rng.normal(0.0, 1.0, (seeds, episodes))


def _stratified_interval(scores: np.ndarray, seed: int) -> tuple[float, float]:
    """rliable's stratified bootstrap of the IQM (seeds resampled within each episode, as if each
    episode had its own independent runs): the design the leaderboard used to report."""
    result = stats.bootstrap(
        [scores[:, j] for j in range(scores.shape[1])],
        lambda *cols, axis=-1: stats.trim_mean(np.concatenate(cols, axis=axis), 0.25, axis=axis),
        n_resamples=1000,
        vectorized=True,
        paired=False,
        method="percentile",
        rng=np.random.default_rng(seed),
    )
    return result.confidence_interval.low, result.confidence_interval.high


def test_iqm_is_the_mean_of_the_middle_half():
    assert iqm(np.array([[1.0, 10.0], [2.0, 20.0]])) == 6.0  # drops 1 and 20
    assert iqm(np.arange(8.0)) == np.mean([2, 3, 4, 5])
    assert iqm(np.array([1.0, 2.0, 9.0])) == pytest.approx(4.0)  # int(0.25 n) cut from each end: none of 3


def test_a_seed_scores_its_mean_and_the_headline_is_the_iqm_of_five_seeds():
    scores = np.array([[1.0, 3.0], [2.0, 2.0], [4.0, 6.0], [10.0, 10.0], [0.0, 0.0]])  # means 2, 2, 5, 10, 0
    s = over_seeds(scores)
    assert s["seed_scores"] == [2.0, 2.0, 5.0, 10.0, 0.0] and s["iqm"] == 3.0  # the middle three: 2, 2, 5
    assert (s["seeds"], s["episodes"], s["mean"]) == (5, 2, 3.8)
    assert s["ci_low"] <= s["iqm"] <= s["ci_high"] and over_seeds(scores) == s  # seeded: the same every run


def test_the_interval_is_at_least_the_t_interval_over_seed_means_with_a_strong_seed_effect():
    """Where the old stratified interval is several times narrower than Student's t interval over the
    five seeds' means, the interval over whole seeds is at least as wide as it."""
    scores = _synthetic(np.random.default_rng(1))
    means = scores.mean(axis=1)
    t_low, t_high = stats.t.interval(0.95, len(means) - 1, loc=means.mean(), scale=stats.sem(means))
    s = over_seeds(scores)
    assert s["ci_low"] <= t_low and s["ci_high"] >= t_high
    low, high = _stratified_interval(scores, 0)
    assert (high - low) < 0.5 * (t_high - t_low)  # the design it replaces


def test_the_interval_covers_the_true_centre_at_about_its_level():
    """200 synthetic experiments of 5 seeds with a strong seed effect: the interval over whole seeds
    covers the true centre in about 95 % of them (0.90 allows 3.2 binomial standard deviations of
    200 draws at 0.95); the stratified interval, blind to the seed effect, in far fewer."""
    rng = np.random.default_rng(7)
    hits = stratified_hits = 0
    for k in range(200):
        scores = _synthetic(rng)
        s = over_seeds(scores, resamples=800, seed=k)
        hits += s["ci_low"] <= 5.0 <= s["ci_high"]
        low, high = _stratified_interval(scores, k)
        stratified_hits += low <= 5.0 <= high
    assert hits / 200 >= 0.90
    assert stratified_hits / 200 <= 0.5


def test_one_seed_has_no_interval():
    s = over_seeds(np.array([[1.0, 2.0, 3.0]]))
    assert s["iqm"] == 2.0 and np.isnan(s["ci_low"]) and np.isnan(s["ci_high"])


def test_probability_of_improvement_is_rliables_on_lower_is_better_scores():
    """Two seeds on three cells against a reference: seed 0 is better on cells 0 and 1, seed 1 on
    cell 0 and tied on cell 2: per cell (2/2, 1/2, 0.5/2) -> mean 7/12."""
    reference = np.array([5.0, 5.0, 5.0])
    scores = np.array([[1.0, 4.0, 6.0], [2.0, 9.0, 5.0]])
    assert probability_of_improvement(scores, reference) == pytest.approx(7 / 12)
    assert probability_of_improvement(reference[None, :], reference) == 0.5
    assert probability_of_improvement(scores, None) is None


def test_seeded_names_group_by_agent():
    assert split_seed("residual-ppo@seed12") == ("residual-ppo", 12) and split_seed("ppo") is None
    assert seed_groups(["feedforward", "ppo@seed1", "ppo@seed0", "sac@seed0"]) == {
        "ppo": {0: "ppo@seed0", 1: "ppo@seed1"},
        "sac": {0: "sac@seed0"},
    }


def test_the_leaderboard_has_one_row_per_algorithm_and_every_seed_in_its_own_section():
    """Five seeds of `x` and the feedforward on two plants of one task: the ranking has the rows
    `x` and `feedforward`, `x`'s score the IQM of its seeds' means, and the seeds' rows are in
    ``seed_ranking`` and the section on training seeds."""
    from dea_gym.benchmark.grid import BenchmarkSpec
    from dea_gym.benchmark.leaderboard import aggregate, to_markdown

    class Spec:  # the fields aggregate reads (BenchmarkSpec checks agents against the registry)
        agents = ("feedforward", *(f"x@seed{k}" for k in range(5)))
        tasks = ("sine-5hz",)
        plants = 1
        profiles = ("twin",)
        dt = 1e-3
        realisations = 1
        split = "test"
        episodes = BenchmarkSpec.episodes
        episodes_sha256 = BenchmarkSpec.episodes_sha256

    e = {"feedforward": (4.0, 6.0), **{f"x@seed{k}": (k + 1.0, k + 2.0) for k in range(5)}}  # seed means 1.5 .. 5.5
    metrics = dict(e_rms_meas=1.0, max_abs_e=1.0, rel_e_rms=1.0, v_rms=1.0, dv_rms=1.0, failure=None, experiment_s=0.0)
    payloads = {
        (a, "sine-5hz", "twin", i, 0): {
            "metrics": {"e_rms": v[i], **metrics},
            "trials": 0,
            "knowledge": {"model": "none", "identified": "", "simulator_family": False, "preview": True},
            "commit": {"commit": "x"},
            "versions": {},
        }
        for a, v in e.items()
        for i in (0, 1)
    }
    board = aggregate(Spec(), payloads)
    rows = {r["agent"]: r for r in board.ranking}
    assert set(rows) == {"x", "feedforward"} and len(board.seed_ranking) == 6
    assert rows["x"]["seeds"] == 5 and rows["x"]["mean_e_rms"] == 3.5  # the middle three of 1.5 .. 5.5
    assert rows["x"]["vs_feedforward"] == 3.5 / 5.0 and rows["feedforward"]["seeds"] is None
    assert rows["x"]["mean_e_rms_ci"][0] <= 3.5 <= rows["x"]["mean_e_rms_ci"][1]
    # plant 0 (feedforward 4): seeds 0-2 lower, seed 3 ties: 3.5 / 5; plant 1 (6): seeds 0-3 lower, seed 4 ties: 4.5 / 5
    assert rows["x"]["p_better"] == pytest.approx((0.7 + 0.9) / 2)
    md = to_markdown(board)
    assert "### Every training seed" in md and "| x@seed4" in md
    assert board.performance_profile["fraction"]["feedforward"][-1] == 1.0


def test_the_interval_of_an_error_stays_at_or_above_zero():
    """One seed far off (heavy tails): Student's t reaches below 0, an e_rms cannot."""
    scores = np.array([[1.0, 1.2], [1.1, 0.9], [1.0, 1.0], [0.9, 1.1], [60.0, 80.0]])
    assert over_seeds(scores)["ci_low"] < 0.0
    s = over_seeds(scores, least=0.0)
    assert s["ci_low"] >= 0.0 and s["ci_high"] == over_seeds(scores)["ci_high"]
