"""The reference optimum: its optimiser finds a voltage sequence that is known to exist, its windows start
where the plant is (the disturbance's clock included), its store is reused only for the same twin
data, control period and settings, and the leaderboard divides by it."""

from __future__ import annotations

import re
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from dea_gym import cli
from dea_gym.benchmark import BenchmarkSpec
from dea_gym.benchmark.grid import Cell
from dea_gym.benchmark.leaderboard import ORACLE_ROW
from dea_gym.benchmark.oracle import (
    CONVERGENCE_TOLERANCE,
    OptimumStore,
    OracleSettings,
    Start,
    check_convergence,
    entry_key,
    optima,
    optimum_voltages,
    oracle_cells,
    profile_data_sha256,
    run_from,
)
from dea_gym.physics import jit
from dea_gym.physics.feedforward import visco_voltages
from dea_gym.plant import PROFILES, Plant, twin_data_sha256
from dea_gym.tasks.trajectories import Sampled

DT = 1e-3
UM = 1e-6


def _true_x(config, volts: np.ndarray) -> np.ndarray:
    plant, x = Plant(config), []
    for v in volts:
        plant.step(float(v), DT)
        x.append(plant.x)
    return np.array(x)


@pytest.mark.slow
def test_the_optimiser_finds_a_sequence_that_reaches_the_target_exactly():
    """The target is the twin's own response to a known voltage sequence (DAC off), so some sequence
    reaches it with zero error: the receding horizon must get there from Eq. (2)'s guess, whose
    error is the amplifier lag it does not invert (0.19 µm here)."""
    config = replace(PROFILES["twin"], dac=None)
    t = np.arange(500) * DT
    volts = 3000.0 + 1500.0 * np.sin(2 * np.pi * 3.0 * t) * (1.0 - np.exp(-t / 0.05))
    x = _true_x(config, volts)
    target = Sampled(times=np.arange(501) * DT, positions=np.concatenate([[0.0], x]))  # a spline through x
    assert np.allclose(target.position((np.arange(500) + 1) * DT), x, rtol=0, atol=1e-15)

    def e_rms(v: np.ndarray) -> float:
        return float(np.sqrt(np.mean((_true_x(config, v) - x) ** 2)) / UM)

    guess = e_rms(np.minimum(visco_voltages(target, DT, 500, config.membrane)[0], config.amplifier.v_max))
    with jit.one_thread():
        found = e_rms(optimum_voltages(PROFILES["twin"], target, DT, OracleSettings(window=200, commit=100)))
    assert guess > 0.1
    assert found < 1e-6, f"the optimiser stopped at {found} µm of a reachable target"


@pytest.mark.parametrize("profile", ["twin+load-step", "twin+mass-step", "twin"])
def test_a_window_starts_where_the_plant_is_on_the_disturbance_clock(profile):
    """From ``Start.of(plant)`` after 1.2 s, the batch simulation continues the plant exactly (the
    load steps at 0.5 s and the mass steps at 1.0 s are already on); started at elapsed 0 it would
    not, which this test also shows so that it can fail."""
    config = replace(PROFILES[profile], dac=None)
    volts = 4000.0 + 1000.0 * np.sin(np.arange(1500) * DT * 2 * np.pi)
    plant = Plant(config)
    for v in volts[:1200]:
        plant.step(float(v), DT)
    start = Start.of(plant)
    w = (volts[1200:, None] / 1e3) ** 2
    continued = run_from(config, start, w, DT)[:, 0]
    expected = []
    for v in volts[1200:]:
        plant.step(float(v), DT)
        expected.append(plant.x)
    np.testing.assert_allclose(continued, expected, rtol=1e-12, atol=0)
    restarted = run_from(config, replace(start, elapsed=0), w, DT)[:, 0]
    assert np.array_equal(restarted, continued) == (profile == "twin")


def _entry(cell: Cell, e: float, **changes) -> dict:
    entry = {
        "e_rms": e,
        "failure": None,
        "seconds": 1.0,
        "seed": cell.seed,
        "twin_data_sha256": profile_data_sha256(cell.profile),
        "dt": cell.dt,
        "window": 300,
        "commit": 150,
        "iterations": 6,
    }
    return entry | changes


def test_the_store_counts_an_entry_only_for_the_same_twin_data_period_and_settings(tmp_path):
    store = OptimumStore(tmp_path / "optimum.json")
    cell = Cell("oracle", "stair", "twin-creep", 1, DT)
    assert store.get(cell) is None  # no file yet
    store.put(cell, _entry(cell, 0.5))
    other = replace(cell, task="triangle-1")
    store.put(other, _entry(other, 0.1))
    assert store.get(cell)["e_rms"] == 0.5 and store.get(other)["e_rms"] == 0.1  # put keeps the others
    assert profile_data_sha256("twin-creep") == twin_data_sha256("twin-creep") != twin_data_sha256("twin")
    assert profile_data_sha256("ood-heavy") == profile_data_sha256("twin+load-step") == twin_data_sha256("twin")
    assert profile_data_sha256("nominal") == "none"
    for changed in ({"twin_data_sha256": twin_data_sha256("twin")}, {"dt": 2e-3}, {"window": 200}):
        store.put(cell, _entry(cell, 0.5, **changed))
        assert store.get(cell) is None, changed
    assert OptimumStore(store.path, OracleSettings(window=200)).get(cell)["e_rms"] == 0.5
    assert store.get(replace(cell, dt=2e-3)) is None


def test_a_corrupt_store_is_an_error_that_names_it(tmp_path):
    path = tmp_path / "optimum.json"
    path.write_text('{"stair/twin/0": {"e_rms": 0.5')
    with pytest.raises(ValueError, match=re.escape(f"reference optimum file {path} is corrupt")):
        OptimumStore(path).entries()
    path.write_text("[1, 2]")
    with pytest.raises(ValueError, match="must hold a JSON object of entries"):
        OptimumStore(path).entries()


def test_optima_reuse_the_store_and_compute_only_what_is_missing(tmp_path, monkeypatch):
    """Two of the grid's three plants are stored; only the third is computed, stored with the
    command that computes the grid, and a failed optimum is NaN."""
    import dea_gym.benchmark.oracle as oracle

    spec = BenchmarkSpec(agents=("feedforward",), tasks=("sine-5hz",), plants=2, profiles=("twin",))
    cells = oracle_cells(spec)
    store = OptimumStore(tmp_path / "optimum.json")
    store.put(cells[0], _entry(cells[0], 0.9))
    store.put(cells[1], _entry(cells[1], 0.8, failure="breakdown"))
    computed = []

    def fake(cell, settings):
        computed.append(cell)
        return _entry(cell, 0.7)

    monkeypatch.setattr(oracle, "compute_optimum", fake)
    optimum = optima(spec, store, lambda msg: None, executor="serial")
    assert computed == [cells[2]]
    assert optimum[("sine-5hz", "twin", 0)] == 0.9 and np.isnan(optimum[("sine-5hz", "twin", 1)])
    assert optimum[("sine-5hz", "twin", 2)] == 0.7
    stored = store.entries()[entry_key(cells[2])]
    assert stored["command"].startswith("dea-gym oracle --tasks sine-5hz --plants 2 --plant twin --dt 1 ")
    optima(spec, store, lambda msg: None, executor="serial")
    assert len(computed) == 1  # all three reused now


def test_dea_gym_oracle_prints_the_stored_floor_and_checks_its_settings(tmp_path, capsys):
    store = OptimumStore(tmp_path / "optimum.json")
    cell = Cell("oracle", "sine-5hz", "twin", 0, DT)
    store.put(cell, _entry(cell, 0.866))
    args = ["oracle", "--tasks", "sine-5hz", "--plants", "0", "--plant", "twin", "--store", str(store.path)]
    assert cli.main(args) == 0
    assert re.search(r"\| sine-5hz +\| twin +\| 0 +\| 0\.866 +\|", capsys.readouterr().out)
    assert cli.main([*args, "--commit", "400"]) == 2
    assert "OracleSettings.commit must be <= window (300); got 400" in capsys.readouterr().err
    (tmp_path / "optimum.json").write_text("{")
    assert cli.main(args) == 2
    assert "is corrupt" in capsys.readouterr().err


def test_the_committed_floor_covers_every_calibrated_instance_on_todays_twin_data():
    """``results/oracle/optimum.json`` holds an entry for every task on the calibrated instance of
    every profile of the three tracks, made on today's twin data with the default settings, so the
    benchmark reuses it (a changed twin fails here: rerun ``dea-gym oracle --track all --plants 0``);
    the randomised test plants it holds are on today's seeds (the leaderboard compares with the
    optimum on those and says on how many cells)."""
    from dea_gym.benchmark.grid import TRACKS, track_plants, track_profiles

    store = OptimumStore(Path(__file__).resolve().parent.parent / "results" / "oracle" / "optimum.json")
    entries = store.entries()
    for track in TRACKS:
        spec = BenchmarkSpec(
            agents=("feedforward",), tasks="all", plants=track_plants(track), profiles=track_profiles(track)
        )
        cells = oracle_cells(spec)
        missing = [entry_key(c) for c in cells if not c.randomize and store.get(c, entries) is None]
        assert not missing, f"{store.path}: no entry on today's twin data for {missing[:5]}"
        stale = [
            entry_key(c) for c in cells if c.randomize and entry_key(c) in entries and store.get(c, entries) is None
        ]
        assert not stale, f"{store.path}: entries of other seeds or twin data for {stale[:5]}"
    assert all(e["failure"] is None and 0 < e["e_rms"] < 5 for e in entries.values())


def test_the_benchmark_command_shows_the_stored_floor(tmp_path, capsys):
    """``dea-gym benchmark --oracle PATH`` reuses the stored optimum: the leaderboard has the oracle's
    row and every agent's ratio to it (here nothing is computed: the one entry is stored)."""
    store = OptimumStore(tmp_path / "optimum.json")
    cell = Cell("oracle", "sine-5hz", "twin", 0, DT)
    store.put(cell, _entry(cell, 0.866))
    args = ["benchmark", "--agents", "feedforward", "--tasks", "sine-5hz", "--plants", "0", "--plant", "twin"]
    out = tmp_path / "out"
    assert cli.main([*args, "--executor", "serial", "--out", str(out), "--oracle", str(store.path)]) == 0
    md = (out / "leaderboard.md").read_text()
    assert re.search(rf"\| {re.escape(ORACLE_ROW)} +\| 0\.866 +\|", md) and "## Ratio to the reference optimum" in md
    assert f"--oracle {store.path}" in md
    assert "reference optimum: computing" not in capsys.readouterr().err


def test_a_convergence_check_finds_the_optimum_again_with_doubled_settings(tmp_path, monkeypatch):
    """A sample of the stored entries is found again with the window, commit and iterations doubled;
    each entry keeps the change, and an entry moved by more than 1 % is not converged."""
    import dea_gym.benchmark.oracle as oracle

    spec = BenchmarkSpec(agents=("feedforward",), tasks=("sine-5hz",), plants=2, profiles=("twin",))
    cells = oracle_cells(spec)
    store = OptimumStore(tmp_path / "optimum.json")
    for cell in cells:
        store.put(cell, _entry(cell, 1.0))
    found_again = {300 * 2: 0.98}  # a doubled window finds 2 % lower: not converged

    def fake(cell, settings):
        assert (settings.window, settings.commit, settings.iterations) == (600, 300, 12)
        return _entry(cell, found_again[settings.window]) | {"window": 600, "commit": 300, "iterations": 12}

    monkeypatch.setattr(oracle, "compute_optimum", fake)
    checks = check_convergence(spec, store, 2, lambda msg: None, executor="serial")
    assert len(checks) == 2 and set(checks) <= {entry_key(c) for c in cells}
    for key, check in checks.items():
        assert check["change"] == pytest.approx(-0.02) and check["converged"] is False
        assert store.entries()[key]["convergence"] == check
    assert check_convergence(spec, store, 2, lambda msg: None, executor="serial") == checks  # the same sample, kept
    assert all(store.entries()[k].get("convergence") is None for k in {entry_key(c) for c in cells} - set(checks))


def test_no_agent_beats_the_reference_optimum_on_any_cell_by_more_than_its_check():
    """On every committed track, each episode whose plant has a reference optimum: no agent's true
    e_rms is below the optimum's by more than the convergence check's tolerance (1 %, or the largest
    change a check found, if larger). Below it, the optimiser stopped short there: the optimum is
    no upper bound of the floor on that cell and must be found again with more effort."""
    import csv

    from dea_gym.benchmark.grid import TRACKS, track_folder

    root = Path(__file__).resolve().parent.parent / "results"
    entries = OptimumStore(root / "oracle" / "optimum.json").entries()
    changes = [abs(e["convergence"]["change"]) for e in entries.values() if "convergence" in e]
    tolerance = max([CONVERGENCE_TOLERANCE, *changes])
    below = []
    for track in TRACKS:
        with (track_folder(root, track) / "episodes.csv").open(newline="") as f:
            for row in csv.DictReader(f):
                entry = entries.get(f"{row['task']}/{row['profile']}/{row['plant']}")
                if (
                    entry is None
                    or entry["failure"] is not None
                    or (row["randomize"] == "True") != (entry["plant"] > 0)
                ):
                    continue
                if int(row["plant"]) > 0 and int(row["seed"]) != entry["seed"]:
                    continue  # an entry of another draw (the store's key is the plant index)
                if float(row["e_rms"]) < entry["e_rms"] * (1 - tolerance):
                    below.append(f"{row['agent']} on {row['task']}/{row['profile']}/{row['plant']}: {row['e_rms']}")
    assert not below, f"below the reference optimum by more than {tolerance:.1%}: {below[:5]} ({len(below)} in all)"
