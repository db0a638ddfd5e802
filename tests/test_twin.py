"""The digital twin: the paper's experiments on it land on the paper's numbers (the CI check that
the feedforward baseline reaches paper-level e_rms), its qualitative effects, failures and safety."""

import dataclasses
import json
from importlib.resources import files

import gymnasium as gym
import numpy as np
import pytest

import dea_gym  # noqa: F401
from baselines import Feedforward
from dea_gym.envs import DEAActuatorEnv, failure_name
from dea_gym.evaluation import run_episode
from dea_gym.experiments import paper_numbers, run_paper_experiments
from dea_gym.physics.model import FAILURES
from dea_gym.plant import (
    HARDWARE,
    HARDWARE_DATA,
    PROFILES,
    TWIN_MEMBERS,
    load_twin_values,
    run_open_loop,
    twin_config,
)
from dea_gym.reproduce import FITTED, HELD_OUT, ROWS, nominal_settling
from dea_gym.tasks import PAPER_TASKS

PAPER_E_RMS = {"triangle-1": 2.7, "triangle-2": 3.2, "triangle-3": 4.2, "sine-0.5hz": 6.0, "sine-5hz": 9.0}
MEMBERS = list(TWIN_MEMBERS)


@pytest.fixture(scope="module")
def numbers_of():
    """The paper's numbers measured on each twin member (and on ``nominal``), computed once."""
    cache = {}

    def get(profile):
        if profile not in cache:
            cache[profile] = paper_numbers(run_paper_experiments(PROFILES[profile], seed=0))
        return cache[profile]

    return get


@pytest.fixture(scope="module")
def twin_run():
    return run_paper_experiments(PROFILES["twin"], seed=0)


def test_every_member_is_calibrated():
    assert set(MEMBERS) <= set(PROFILES), "run scripts/calibrate_twin.py"


@pytest.mark.slow
def test_nominal_settles_in_the_papers_time(numbers_of):
    """The settling definition (dea_gym.experiments) gives the paper's 0.30 s on the paper's own
    Eq. (1): the paper says its experiment and its Eq. (1) simulation agree on about 0.30 s."""
    assert numbers_of("nominal")["settling_time"] == pytest.approx(0.30, abs=0.03)
    assert nominal_settling() == numbers_of("nominal")["settling_time"]


@pytest.mark.slow
@pytest.mark.parametrize("member", MEMBERS)
@pytest.mark.parametrize("row", ROWS, ids=[r.key for r in ROWS])
def test_reproduction_lands_in_the_paper_band(numbers_of, member, row):
    """Every number of each member's reproduction table is within its band: the fitted feedforward
    errors within ±20 % of the paper, the held-out ones predicted within ±25 %; fn 1 %, resonance
    amplitude 15 %, settling ±15 % of Eq. (1)'s, rising 6-10 ms, mu 5 %."""
    assert row.within(float(numbers_of(member)[row.key]) * row.scale), (member, row.key, numbers_of(member)[row.key])


def test_at_least_three_tracking_numbers_are_held_out():
    """The calibration fits none of the held-out numbers, and each member's file records them."""
    tracking = [r.key for r in ROWS if "meas" in r.key]
    assert len(HELD_OUT) >= 3 and set(HELD_OUT) <= set(tracking) and not set(HELD_OUT) & set(FITTED)
    for member in MEMBERS:
        data = json.loads((files("dea_gym") / "data" / TWIN_MEMBERS[member]).read_text())
        assert data["calibration"]["held_out"] == list(HELD_OUT)
        assert not set(data["calibration"]["targets"]) & set(HELD_OUT)


@pytest.mark.parametrize("member", MEMBERS)
def test_stair_memory(numbers_of, member):
    """Stair 4 ends above stair 2 for the same 90 um target (viscoelastic memory, Fig. 5)."""
    assert numbers_of(member)["stair4_final"] > numbers_of(member)["stair2_final"]


def test_every_hardware_value_has_a_source():
    """Each number of dea_gym/data/hardware.json says where it comes from; an assumption says what
    range was considered."""
    data = json.loads((files("dea_gym") / "data" / HARDWARE_DATA).read_text())
    entries = {k: v for k, v in data.items() if isinstance(v, dict)}
    assert set(entries) == set(HARDWARE) and entries
    for name, entry in entries.items():
        assert {"value", "unit", "source"} <= set(entry), name
        kind = entry["source"].split(":")[0].replace(",", " ").split()[0]  # e.g. "datasheet, rounded, as bounds: ..."
        assert kind in ("datasheet", "derived", "assumption"), (name, entry["source"])
        if kind == "assumption":
            assert "range considered" in entry["source"] or "bounds" in entry["source"], name


@pytest.mark.parametrize("member", MEMBERS)
def test_member_fixes_what_it_does_not_fit_with_a_source(member):
    data = json.loads((files("dea_gym") / "data" / TWIN_MEMBERS[member]).read_text())
    assert data["reading"]
    assert all(entry["source"] for entry in data["fixed"].values())
    assert set(data["fitted"]) | set(data["fixed"]) >= {"sensor_noise", "sensor_offset"}


@pytest.mark.slow
def test_reproduce_writes_each_plant_and_the_ensemble_side_by_side(tmp_path, numbers_of):
    from dea_gym import cli

    assert cli.main(["reproduce", "--plant", "nominal,twin-offset", "--out", str(tmp_path)]) == 0
    for plant in ("nominal", "twin-offset"):
        assert (tmp_path / plant / "fig2_identification.png").stat().st_size > 0
        assert "| quantity" in (tmp_path / plant / "reproduction.md").read_text()
    ensemble = (tmp_path / "ensemble.md").read_text()
    assert "| nominal" in ensemble and "twin-offset" in ensemble and "zero error" in ensemble  # twin-offset's reading
    row = next(line for line in ensemble.splitlines() if line.startswith("| feedforward e_rms, sine-0.5hz"))
    assert "held out" in row and f"{numbers_of('twin-offset')['e_rms_meas:sine-0.5hz']:.4g}" in row
    assert " NO" in row  # nominal's feedforward is near perfect: far outside the paper's band


@pytest.mark.parametrize("task", list(PAPER_TASKS))
def test_feedforward_through_the_env_reaches_paper_level_errors(task):
    """The feedforward baseline, run through DEAActuator-v0 on the calibrated twin, stays within
    ±25 % of the paper's e_rms (measured displacement) on every task."""
    m = run_episode(Feedforward(), task, plant="twin", seed=0).metrics
    if task == "stair":
        assert m["stair2_osc_meas"] == pytest.approx(11.3, rel=0.25)
        assert m["stair2_steady_meas"] == pytest.approx(5.3, rel=0.25)
    else:
        assert m["e_rms_meas"] == pytest.approx(PAPER_E_RMS[task], rel=0.25)
    assert m["failure"] is None


def _loop_area(volts, x):
    """Area enclosed by the voltage-displacement curve, V m (trapezoids)."""
    return abs(np.sum(0.5 * (volts[1:] + volts[:-1]) * np.diff(x)))


def test_hysteresis_loop_and_rate_dependence(twin_run):
    """Voltage vs displacement encloses a loop on a triangle (Fig. 3(c)), which Eq. (1) does not,
    and the slower ramp reaches further at the same voltage (Fig. 2(b): creep)."""
    volts, r = twin_run.feedforward["triangle-3"]
    area = _loop_area(volts, r.x)
    assert area > 1e-3  # a loop ~1 µm wide over ~4 kV
    nominal = run_open_loop(PROFILES["nominal"], volts, 1e-3)
    assert _loop_area(volts, nominal.x) < area / 20
    (v_fast, fast), (v_slow, slow) = twin_run.ramps
    at = lambda v, r, level: r.x[np.argmax(v >= level)]  # noqa: E731  displacement when the rising ramp crosses 3 kV
    assert at(v_slow, slow, 3000.0) > at(v_fast, fast, 3000.0)


@pytest.mark.parametrize("member", MEMBERS)
def test_twin_defaults_come_from_the_calibration_file(member):
    assert twin_config(load_twin_values(member)) == PROFILES[member]


def test_default_env_is_the_randomised_twin():
    env = gym.make("DEAActuator-v0")
    base = env.unwrapped
    assert base.plant_name == "twin" and base.randomization is not None
    env.reset(seed=1)
    mu1 = base.plant.membrane.mu
    env.reset(seed=2)
    assert base.plant.membrane.mu != mu1
    assert base.plant.membrane.visco_mu != PROFILES["twin"].membrane.visco_mu
    fixed = DEAActuatorEnv(plant="twin", randomize=False)
    fixed.reset(seed=3)
    assert fixed.plant.config == PROFILES["twin"]


def test_breakdown_ends_the_episode():
    """A full-voltage step on a twin whose membrane breaks down at 60 MV/m (the calibrated 90 MV/m
    is only reached by an aggressive step's overshoot on some randomised plants)."""
    weak = dataclasses.replace(PROFILES["twin"], breakdown_field=60e6)
    env = gym.make("DEAActuator-v0", plant=weak, randomize=False, task="stair")
    obs, info = env.reset(seed=0)
    for _ in range(3000):
        obs, reward, terminated, truncated, info = env.step(np.array([1.0], dtype=np.float32))
        assert np.all(np.isfinite(obs))
        if terminated:
            break
    assert terminated and failure_name(info["failure"]) == "breakdown"


@pytest.mark.slow
def test_random_actions_never_produce_nan():
    """10^5 random-action steps over randomised twin plants: finite observations and rewards."""
    env = gym.make("DEAActuator-v0")
    rng = np.random.default_rng(0)
    env.reset(seed=0)
    env.action_space.seed(0)
    for _ in range(100_000):
        obs, reward, terminated, truncated, info = env.step(rng.uniform(-1, 1, size=1).astype(np.float32))
        assert np.all(np.isfinite(obs)) and np.isfinite(reward)
        assert np.isfinite(info["x"]) and np.isfinite(info["voltage"])
        if terminated:
            assert failure_name(info["failure"]) in FAILURES
        if terminated or truncated:
            env.reset()
