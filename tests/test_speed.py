"""bench-speed runs end to end and reports consistent figures (no timing is asserted)."""

from __future__ import annotations

import json

import pytest

from dea_gym import speed
from dea_gym.cli import main

pytestmark = pytest.mark.slow  # the whole module: see conftest.py


def test_measure_reports_every_line_with_ratios_to_pendulum():
    result = speed.measure(duration=0.05, sizes=[16], memory=True)
    figures = {(f["name"], f["num_envs"]): f for f in result["figures"]}
    pendulum = figures[("Pendulum-v1", 1)]["steps_per_s"]
    sync = figures[("SyncVectorEnv(Pendulum-v1)", 256)]["steps_per_s"]
    twin = figures[("DEAActuator-v0 twin", 1)]
    vector = figures[("DEAActuator-v0 twin vector", 16)]
    assert twin["ratio"] == pytest.approx(twin["steps_per_s"] / pendulum)
    assert vector["ratio"] == pytest.approx(vector["steps_per_s"] / sync)
    assert vector["peak_memory_mb"] > 0 and vector["memory_per_env_kb"] == pytest.approx(
        vector["peak_memory_mb"] * 1024 / 16
    )
    assert "DEAActuator-v0 twin vector" in speed.format_table(result)


def test_the_speed_script_checks_the_targets_it_has_figures_for(capsys):
    import runpy
    from pathlib import Path

    script = runpy.run_path(str(Path(__file__).parents[1] / "scripts" / "bench_speed.py"), run_name="bench_speed")
    script["main"](["--duration", "0.05", "--sizes", "16", "--no-memory", "--no-profile", "--json"])
    result = json.loads(capsys.readouterr().out)
    assert set(result["targets_met"]) == {"scalar twin / Pendulum-v1 >= 1"}  # no N=4096 line asked


def test_profile_names_the_physics(capsys):
    rows = speed.profile("scalar", 50, top=100)
    assert any(r["function"].endswith(("(advance)", "(step_one)")) for r in rows)  # the physics, in Python or compiled
    assert all(0.0 <= r["own_share"] <= 1.0 for r in rows)


def test_cli_bench_speed_prints_json(capsys):
    assert main(["bench-speed", "--duration", "0.05", "--sizes", "8", "--no-memory", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert [f["num_envs"] for f in out["figures"]] == [1, 1, 1, 256, 8]


def test_the_step_breakdown_script_times_parts_that_exist(capsys):
    """``scripts/step_breakdown.py`` wraps parts of the vector env by name: a renamed part fails here,
    not when someone next wants the breakdown."""
    import runpy
    from pathlib import Path

    script = runpy.run_path(str(Path(__file__).parents[1] / "scripts" / "step_breakdown.py"), run_name="step_breakdown")
    script["main"](["--num-envs", "8", "--steps", "20", "--runs", "1"])
    out = capsys.readouterr().out
    assert "ms per step" in out and "episode draws (resets)" in out and "reference windows" in out
