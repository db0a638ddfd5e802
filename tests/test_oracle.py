"""The oracle floor: its optimiser finds a voltage sequence that is known to exist, its windows start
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
    FloorStore,
    OracleSettings,
    Start,
    entry_key,
    floor_voltages,
    floors,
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
        found = e_rms(floor_voltages(PROFILES["twin"], target, DT, OracleSettings(window=200, commit=100)))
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
    store = FloorStore(tmp_path / "floor.json")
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
    assert FloorStore(store.path, OracleSettings(window=200)).get(cell)["e_rms"] == 0.5
    assert store.get(replace(cell, dt=2e-3)) is None


def test_a_corrupt_store_is_an_error_that_names_it(tmp_path):
    path = tmp_path / "floor.json"
    path.write_text('{"stair/twin/0": {"e_rms": 0.5')
    with pytest.raises(ValueError, match=re.escape(f"oracle floor file {path} is corrupt")):
        FloorStore(path).entries()
    path.write_text("[1, 2]")
    with pytest.raises(ValueError, match="must hold a JSON object of entries"):
        FloorStore(path).entries()


def test_floors_reuse_the_store_and_compute_only_what_is_missing(tmp_path, monkeypatch):
    """Two of the grid's three plants are stored; only the third is computed, stored with the
    command that computes the grid, and a failed floor is NaN."""
    import dea_gym.benchmark.oracle as oracle

    spec = BenchmarkSpec(agents=("feedforward",), tasks=("sine-5hz",), plants=2, profiles=("twin",))
    cells = oracle_cells(spec)
    store = FloorStore(tmp_path / "floor.json")
    store.put(cells[0], _entry(cells[0], 0.9))
    store.put(cells[1], _entry(cells[1], 0.8, failure="breakdown"))
    computed = []

    def fake(cell, settings):
        computed.append(cell)
        return _entry(cell, 0.7)

    monkeypatch.setattr(oracle, "compute_floor", fake)
    floor = floors(spec, store, lambda msg: None)
    assert computed == [cells[2]]
    assert floor[("sine-5hz", "twin", 0)] == 0.9 and np.isnan(floor[("sine-5hz", "twin", 1)])
    assert floor[("sine-5hz", "twin", 2)] == 0.7
    stored = store.entries()[entry_key(cells[2])]
    assert stored["command"].startswith("dea-gym oracle --tasks sine-5hz --plants 2 --plant twin --dt 1 ")
    floors(spec, store, lambda msg: None)
    assert len(computed) == 1  # all three reused now


def test_dea_gym_oracle_prints_the_stored_floor_and_checks_its_settings(tmp_path, capsys):
    store = FloorStore(tmp_path / "floor.json")
    cell = Cell("oracle", "sine-5hz", "twin", 0, DT)
    store.put(cell, _entry(cell, 0.866))
    args = ["oracle", "--tasks", "sine-5hz", "--plants", "0", "--plant", "twin", "--store", str(store.path)]
    assert cli.main(args) == 0
    assert re.search(r"\| sine-5hz +\| twin +\| 0 +\| 0\.866 +\|", capsys.readouterr().out)
    assert cli.main([*args, "--commit", "400"]) == 2
    assert "OracleSettings.commit must be <= window (300); got 400" in capsys.readouterr().err
    (tmp_path / "floor.json").write_text("{")
    assert cli.main(args) == 2
    assert "is corrupt" in capsys.readouterr().err


def test_the_committed_floor_covers_every_calibrated_instance_on_todays_twin_data():
    """``results/oracle/floor.json`` holds an entry for every task on the calibrated instance of
    every profile of the three tracks, made on today's twin data with the default settings, so the
    benchmark reuses it (a changed twin fails here: rerun ``dea-gym oracle --track all --plants 0``);
    the randomised test plants it holds are on today's seeds (the leaderboard compares with the
    floor on those and says on how many cells)."""
    from dea_gym.benchmark.grid import TRACKS, track_plants, track_profiles

    store = FloorStore(Path(__file__).resolve().parent.parent / "results" / "oracle" / "floor.json")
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
    """``dea-gym benchmark --oracle PATH`` reuses the stored floor: the leaderboard has the oracle's
    row and every agent's ratio to it (here nothing is computed: the one entry is stored)."""
    store = FloorStore(tmp_path / "floor.json")
    cell = Cell("oracle", "sine-5hz", "twin", 0, DT)
    store.put(cell, _entry(cell, 0.866))
    args = ["benchmark", "--agents", "feedforward", "--tasks", "sine-5hz", "--plants", "0", "--plant", "twin"]
    out = tmp_path / "out"
    assert cli.main([*args, "--executor", "serial", "--out", str(out), "--oracle", str(store.path)]) == 0
    md = (out / "leaderboard.md").read_text()
    assert re.search(rf"\| {re.escape(ORACLE_ROW)} +\| 0\.866 +\|", md) and "## Ratio to the oracle floor" in md
    assert f"--oracle {store.path}" in md
    assert "oracle floor: computing" not in capsys.readouterr().err
