"""The short variant of scripts/soak.py: a few thousand random-action steps, some breaking plants
down or letting them go slack, with zero non-finite values and every failure ending its episode."""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path

import numpy as np
import pytest

from dea_gym.plant import Plant

pytestmark = pytest.mark.slow  # the whole module: see conftest.py

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "soak.py"


@pytest.fixture(scope="module")
def soak():
    spec = importlib.util.spec_from_file_location("soak", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    sys.modules["soak"] = module  # its dataclasses look their module up there
    spec.loader.exec_module(module)
    yield module
    del sys.modules["soak"]


def test_short_soak_finds_nothing_non_finite_and_ends_every_failure(soak, capsys):
    """Seed 5's three plants include a soft one: both breakdown and loss of tension occur (on the
    twin of this calibration; seeds 1-4 and 11 give breakdowns only)."""
    args = [
        "--scalar-steps",
        "3000",
        "--plants",
        "3",
        "--vector-envs",
        "16",
        "--vector-steps",
        "300",
        "--seed",
        "5",
        "--json",
    ]
    assert soak.main(args) == 0
    counts = json.loads(capsys.readouterr().out)
    scalar, vector = counts["scalar"], counts["vector"]
    assert scalar["steps"] == 3000 and vector["steps"] == 16 * 300
    for c in (scalar, vector):
        assert c["non_finite"] == c["outside_space"] == c["unflagged"] == 0
        assert c["failures"].get("breakdown", 0) > 0, "the random actions must exercise the failure path"
        assert c["episodes"] > sum(c["failures"].values())
    assert scalar["failures"].get("loss_of_tension", 0) > 0


def test_the_checks_count_what_they_should(soak, monkeypatch):
    """A plant state made non-finite after each step is counted on every step (the check can fail)."""
    step = Plant.step

    def poisoned(self, command, dt):
        step(self, command, dt)
        self.voltage = np.nan

    monkeypatch.setattr(Plant, "step", poisoned)
    counts = soak.soak_scalar(50, 1, seed=0)
    assert counts.non_finite == counts.steps == 50 and not counts.ok
