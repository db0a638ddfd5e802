"""The paper's Eq. (2) feedforward on the exact Eq. (1) plant."""

import json

import numpy as np
import pytest

from baselines import Feedforward, make_agent
from baselines.feedforward import feedforward_voltages
from dea_gym.agents import AgentContext
from dea_gym.cli import main
from dea_gym.evaluation import run_episode
from dea_gym.physics import PAPER, model
from dea_gym.tasks import PAPER_TASKS, Sinusoid

SMOOTH = [n for n in PAPER_TASKS if n != "stair"]


@pytest.mark.parametrize("task", SMOOTH)
def test_feedforward_tracks_smooth_tasks_on_nominal(task):
    """On Eq. (1) itself a correctly sampled Eq. (2) is nearly exact: <= 0.2 um (issue target)."""
    m = run_episode(Feedforward(), task, plant="nominal").metrics
    assert m["e_rms"] <= 0.2
    assert m["clipped"] == 0 and m["failure"] is None


def test_stair_rings_then_settles_as_in_the_paper():
    """Voltage steps with the jump ignored: each stair rings (the 60 um jump into stair 2 most), then
    settles onto its target since Eq. (1) has no memory."""
    m = run_episode(Feedforward(), "stair", plant="nominal").metrics
    assert 5.0 < m["stair2_osc"] < 20.0
    for i in range(1, 6):
        assert m[f"stair{i}_steady"] < 0.05
    assert m["stair4_final"] == pytest.approx(m["stair2_final"], abs=0.01)


class PointSampledEq2(Feedforward):
    """Eq. (2) evaluated at the sample instants and held: the naive sampling."""

    def reset(self, task, context):
        super().reset(task, context)
        t = np.arange(task.steps(context.dt)) * context.dt
        p = context.model
        lam = model.stretch(task.position(t), p)
        phi_sq = model.inverse_voltage_squared(lam, task.velocity(t) / p.L1, task.acceleration(t) / p.L1, p)
        self._voltages = np.sqrt(np.maximum(phi_sq, 0.0))


def test_zero_order_hold_is_compensated():
    """The naive sampling lags half a period: ~0.56 um on the 5 Hz sine (design card). Ours does not."""
    naive = run_episode(PointSampledEq2(), "sine-5hz").metrics["e_rms"]
    ours = run_episode(Feedforward(), "sine-5hz").metrics["e_rms"]
    assert naive == pytest.approx(0.56, abs=0.1)
    assert ours < naive / 20


def test_impossible_pull_is_clipped_and_counted():
    fast = Sinusoid(duration=0.2, mean=55e-6, amplitude=50e-6, frequency=150.0)
    volts, clipped = feedforward_voltages(fast, 1e-3, 200, PAPER)
    assert clipped > 0 and np.all(volts >= 0.0) and np.all(np.isfinite(volts))
    agent = Feedforward()
    agent.reset(fast, AgentContext(dt=1e-3))
    assert agent.stats["clipped"] == clipped


def test_registry_and_unknown_agent():
    assert isinstance(make_agent("feedforward"), Feedforward)
    with pytest.raises(ValueError, match=r"agent 'oracle' is neither an agent name \(\['feedforward', "):
        make_agent("oracle")


def test_cli_evaluate_writes_json(tmp_path, capsys):
    out = tmp_path / "ff.json"
    assert (
        main(
            ["evaluate", "--agent", "feedforward", "--task", "sine-5hz,stair", "--plant", "nominal", "--json", str(out)]
        )
        == 0
    )
    data = json.loads(out.read_text())
    assert set(data) == {"sine-5hz", "stair"}
    assert data["sine-5hz"]["e_rms"] < 0.2 and "stair2_osc" in data["stair"]
    assert "sine-5hz" in capsys.readouterr().out


def test_cli_rejects_unknown_task(capsys):
    assert main(["evaluate", "--task", "sine-7hz"]) == 2
    assert "--task: unknown ['sine-7hz']; choose 'all' or from" in capsys.readouterr().err
