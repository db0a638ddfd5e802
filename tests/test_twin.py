"""The digital twin: the paper's experiments on it land on the paper's numbers (the CI check that
the feedforward baseline reaches paper-level e_rms), its qualitative effects, failures and safety."""

import dataclasses

import gymnasium as gym
import numpy as np
import pytest

import dea_gym  # noqa: F401
from baselines import Feedforward
from dea_gym.envs import DEAActuatorEnv
from dea_gym.evaluation import run_episode
from dea_gym.experiments import run_paper_experiments, paper_numbers
from dea_gym.plant import FAILURES, PROFILES, load_twin_values, run_open_loop, twin_config
from dea_gym.reproduce import ROWS
from dea_gym.tasks import PAPER_TASKS

PAPER_E_RMS = {"triangle-1": 2.7, "triangle-2": 3.2, "triangle-3": 4.2, "sine-0.5hz": 6.0, "sine-5hz": 9.0}


@pytest.fixture(scope="module")
def twin_run():
    return run_paper_experiments(PROFILES["twin"], seed=0)


@pytest.fixture(scope="module")
def twin_numbers(twin_run):
    return paper_numbers(twin_run)


@pytest.mark.parametrize("row", ROWS, ids=[r.key for r in ROWS])
def test_reproduction_lands_in_the_paper_band(twin_numbers, row):
    """Every number of the reproduction table is within its band (±25 % for the e_rms, 1 % fn,
    15 % resonance amplitude, 0.25-0.35 s settling, 6-10 ms rising, 5 % mu)."""
    assert row.within(float(twin_numbers[row.key]) * row.scale), (row.key, twin_numbers[row.key])


def test_stair_memory(twin_numbers):
    """Stair 4 ends above stair 2 for the same 90 um target (viscoelastic memory, Fig. 5)."""
    assert twin_numbers["stair4_final"] > twin_numbers["stair2_final"]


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


def test_twin_defaults_come_from_the_calibration_file():
    values = load_twin_values()
    assert twin_config(values) == PROFILES["twin"]


def test_default_env_is_the_randomised_twin():
    env = gym.make("DEAActuator-v0")
    base = env.unwrapped
    assert base.plant_name == "twin" and base.randomization is not None
    env.reset(seed=1)
    mu1 = base.plant.p.mu
    env.reset(seed=2)
    assert base.plant.p.mu != mu1
    assert base.plant.p.visco_mu != PROFILES["twin"].membrane.visco_mu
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
    assert terminated and info["failure"] == "breakdown"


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
            assert info["failure"] in FAILURES
        if terminated or truncated:
            env.reset()
