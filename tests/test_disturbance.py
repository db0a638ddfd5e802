"""The ``disturbance`` option: a load on the mass, a drifting sensor zero and a mass step, checked
against closed forms, and kept out of the agent's open-loop experiments."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from dea_gym.agents import AgentContext
from dea_gym.envs.dea_actuator import DEAActuatorEnv
from dea_gym.physics import PAPER, model
from dea_gym.plant import DISTURBANCES, Disturbance, PlantConfig
from dea_gym.tasks import Sinusoid

HOLD = Sinusoid(duration=2.0, mean=40e-6, amplitude=0.0, frequency=1.0)
"""A constant reference: what the reference is does not matter here, the voltage is held."""


def _hold(env: DEAActuatorEnv, volts: float, steps: int) -> list[dict]:
    env.reset(seed=0)
    action = env.voltage_to_action(volts).reshape(1).astype(np.float32)
    return [env.step(action)[4] for _ in range(steps)]


def test_a_load_moves_the_equilibrium_as_the_force_balance_says():
    """Eq. (1) held at 3 kV, a 20 mN load from 0.8 s: just before it and at 2 s (the 63 Hz ring of
    each step decays as e^(-t / 50 ms)) the mass sits where the elastic force balances the
    electrostatic one plus the load, found by scipy's brentq on the closed form (tolerance 1 nm:
    the ring left after 0.8 s and 1.2 s is below 10 pm)."""
    force, volts = 20e-3, 3000.0
    env = DEAActuatorEnv(
        task=HOLD, plant="nominal", randomize=False, disturbance=Disturbance(load_steps=((0.8, force),))
    )
    infos = _hold(env, volts, 2000)

    def balance(lam: float, load: float) -> float:
        return model.elastic_force(lam, PAPER) + model.electrostatic_factor(lam, PAPER) * volts**2 + load / PAPER.L1

    before = PAPER.L1 * (brentq(balance, 1.5, 2.5, args=(0.0,), xtol=1e-15) - PAPER.prestretch1)
    after = PAPER.L1 * (brentq(balance, 1.5, 2.5, args=(force,), xtol=1e-15) - PAPER.prestretch1)
    assert infos[799]["x"] == pytest.approx(before, abs=1e-9)
    assert infos[-1]["x"] == pytest.approx(after, abs=1e-9)
    assert 6e-6 < after - before < 8e-6  # 20 mN over the linear stiffness of 2765 N per unit stretch: 7.2 um


def test_the_sensor_zero_drifts_at_its_rate():
    """On Eq. (1)'s ideal sensor, the reading minus the true displacement is the drift times the
    time since reset (to rounding)."""
    env = DEAActuatorEnv(task=HOLD, plant="nominal", randomize=False, disturbance="offset-drift")
    infos = _hold(env, 2000.0, 1000)
    drift = DISTURBANCES["offset-drift"].offset_drift
    errors = [i["x_meas"] - i["x"] - drift * i["t"] for i in infos]
    assert np.max(np.abs(errors)) < 1e-15


def test_the_mass_steps_at_its_time_and_comes_back_at_reset():
    """``mass-step``: the plant's mass is the twin's until 1 s, then 1.3 times it; a reset restores it."""
    env = DEAActuatorEnv(task=HOLD, plant="twin", randomize=False, disturbance="mass-step")
    mass = env.base_config.membrane.M
    _hold(env, 2000.0, 1000)
    assert env.plant.membrane.M == mass
    env.step(env.voltage_to_action(2000.0).reshape(1).astype(np.float32))
    assert env.plant.membrane.M == pytest.approx(1.3 * mass, rel=1e-15)
    env.reset(seed=0)
    assert env.plant.membrane.M == mass


def test_the_agents_experiments_run_without_the_disturbance():
    """The open-loop experiments come before the episode: on a disturbed plant they record what
    the same plant records without the disturbance."""
    volts = np.full(800, 3000.0)
    plain = PlantConfig()
    loaded = PlantConfig(disturbance=DISTURBANCES["load-step"])
    x_plain = AgentContext.for_plant(plain, 1e-3).run_open_loop(volts).x
    x_loaded = AgentContext.for_plant(loaded, 1e-3).run_open_loop(volts).x
    assert np.array_equal(x_plain, x_loaded)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        (dict(load_amplitude=-1e-3), r"Disturbance.load_amplitude must lie in \[0, 1\]"),
        (dict(load_steps=((0.5,),)), r"Disturbance.load_steps must be pairs \(time s, force N\)"),
        (dict(load_steps=((-1.0, 1e-3),)), r"Disturbance.load_steps\[0\] time must lie in \[0, 10000\]"),
        (dict(mass_step=(1.0, 0.0)), r"Disturbance.mass_step factor must lie in \[0.1, 10\]"),
        (dict(offset_drift=math.nan), r"Disturbance.offset_drift must lie in"),
    ],
)
def test_a_bad_disturbance_names_its_field_and_range(kwargs, message):
    with pytest.raises(ValueError, match=message):
        Disturbance(**kwargs)


def test_an_unknown_disturbance_name_lists_the_names():
    with pytest.raises(ValueError, match=r"disturbance must be None, one of \['load-sine', 'load-step'"):
        DEAActuatorEnv(disturbance="wind")
