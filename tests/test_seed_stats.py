"""IQM over seeds x plants with a stratified bootstrap interval, against hand computations."""

import numpy as np
import pytest

from dea_gym.benchmark.seed_stats import iqm, iqm_interval, seed_groups, split_seed, summarize


def test_iqm_is_the_mean_of_the_middle_half():
    assert iqm(np.array([[1.0, 10.0], [2.0, 20.0]])) == 6.0  # drops 1 and 20
    assert iqm(np.arange(8.0)) == np.mean([2, 3, 4, 5])
    assert iqm(np.array([1.0, 2.0, 9.0])) == pytest.approx(4.0)  # int(0.25 n) cut from each end: none of 3


def test_the_interval_is_the_stratified_bootstrap_enumerated_by_hand():
    """Seeds x plants [[1, 10], [2, 20]]: each resample draws 2 seeds per plant with replacement,
    (a, b) from {1, 2} and (c, d) from {10, 20}; its IQM is (max(a, b) + min(c, d)) / 2, which is
    5.5 (p 3/16), 6 (9/16), 10.5 (1/16) or 11 (3/16). The 2.5th percentile lies inside the mass
    of 5.5 and the 97.5th inside that of 11: those are the interval, exactly. Resampling the
    seeds together across plants (not stratified) could never give 10.5."""
    scores = np.array([[1.0, 10.0], [2.0, 20.0]])
    assert iqm_interval(scores) == (5.5, 11.0)
    low, high = iqm_interval(scores, confidence=0.5)  # 25th and 75th percentiles: 6 and 6 (CDF 0.1875, 0.75)
    assert (low, high) == (6.0, 6.0)
    assert iqm_interval(scores) == iqm_interval(scores)  # seeded: the same interval every run


def test_one_seed_has_no_interval():
    assert all(np.isnan(iqm_interval(np.array([[1.0, 2.0, 3.0]]))))


def test_summary_names_the_best_and_worst_seed():
    scores = np.array([[3.0, 3.0], [1.0, 2.0], [5.0, 4.0]])
    s = summarize(scores, [0, 1, 2])
    assert (s["best_seed"], s["best_seed_mean"], s["worst_seed"], s["worst_seed_mean"]) == (1, 1.5, 2, 4.5)
    assert s["iqm"] == np.mean([3.0, 3.0, 2.0, 4.0]) and s["strata"] == 2 and s["ci_low"] <= s["iqm"] <= s["ci_high"]


def test_seeded_names_group_by_agent():
    assert split_seed("residual-ppo@seed12") == ("residual-ppo", 12) and split_seed("ppo") is None
    assert seed_groups(["feedforward", "ppo@seed1", "ppo@seed0", "sac@seed0"]) == {
        "ppo": {0: "ppo@seed0", 1: "ppo@seed1"},
        "sac": {0: "sac@seed0"},
    }


def test_the_leaderboard_gathers_seeded_agents_into_iqm_and_interval():
    """Two seeds of `x` on two plants of one task, next to the feedforward: the section's IQM,
    interval, best and worst seed, and the ratio to the feedforward, from hand-set scores."""
    from dea_gym.benchmark.leaderboard import Leaderboard, seeded_section, seeded_stats

    class Spec:  # the fields seeded_stats reads (BenchmarkSpec checks agents against the registry)
        agents = ("feedforward", "x@seed0", "x@seed1")
        tasks = ("sine-5hz",)
        plants = 1
        profiles = ("twin",)

    e = {
        ("x@seed0", 0): 1.0,
        ("x@seed0", 1): 10.0,
        ("x@seed1", 0): 2.0,
        ("x@seed1", 1): 20.0,
        ("feedforward", 0): 4.0,
        ("feedforward", 1): 40.0,
    }
    payloads = {(a, "sine-5hz", "twin", i): {"metrics": {"e_rms": v}} for (a, i), v in e.items()}
    stats = seeded_stats(Spec, payloads)["x"]
    task = stats["tasks"]["sine-5hz"]
    assert (task["iqm"], task["ci_low"], task["ci_high"], task["best_seed"], task["worst_seed"]) == (
        6.0,
        5.5,
        11.0,
        0,
        1,
    )
    ratio = stats["vs_feedforward"]  # [[0.25, 0.25], [0.5, 0.5]]: IQM of the middle two
    assert ratio["iqm"] == 0.375 and ratio["seed_means"] == [0.25, 0.5]
    board = Leaderboard({"tasks": list(Spec.tasks)}, [], {}, None, {}, {}, {"x": stats}, {}, {})
    (row,) = [line for line in "\n".join(seeded_section(board, {})).splitlines() if line.startswith("| x")]
    assert "6.000 [5.500, 11.000]" in row and "| 0 (5.500) |" in row and "| 1 (11.000) |" in row
