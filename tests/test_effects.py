"""The keyword options of DEAActuator-v0 that switch a profile's effects off (dea_gym.plant.without_effects)."""

import math
from dataclasses import replace

import gymnasium as gym
import numpy as np
import pytest

import dea_gym  # noqa: F401  (registers DEAActuator-v0)
from dea_gym.envs.dea_actuator import voltage_to_action
from dea_gym.physics import model
from dea_gym.plant import EFFECTS, get_profile, without_effects

TWIN = get_profile("twin")
ALL_OFF = dict.fromkeys(EFFECTS, False)


def test_the_defaults_leave_the_profile_as_it_is():
    assert gym.make("DEAActuator-v0", plant="twin").unwrapped.base_config is TWIN


@pytest.mark.parametrize(
    "effect, expected",
    [
        ("viscoelastic", lambda c: replace(c, membrane=c.membrane.replace(visco_mu=(), visco_tau=()))),
        (
            "amplifier_dynamics",
            lambda c: replace(c, amplifier=replace(c.amplifier, bandwidth=math.inf, slew_rate=math.inf)),
        ),
        ("dac", lambda c: replace(c, dac=None)),
        ("sensor_noise", lambda c: replace(c, sensor=replace(c.sensor, noise=0.0))),
        ("sensor_offset", lambda c: replace(c, sensor=replace(c.sensor, offset=0.0))),
        ("sensor_resolution", lambda c: replace(c, sensor=replace(c.sensor, resolution=0.0))),
        ("sensor_latency", lambda c: replace(c, sensor=replace(c.sensor, latency=0))),
        ("breakdown", lambda c: replace(c, breakdown_field=math.inf)),
    ],
)
def test_each_option_takes_out_its_effect_and_nothing_else(effect, expected):
    profile = get_profile("twin-offset")  # the member with a zero error, so every effect is there
    env = gym.make("DEAActuator-v0", plant="twin-offset", **{effect: False})
    assert env.unwrapped.base_config == expected(profile) != profile


def test_the_twin_without_its_effects_holds_eq1s_static_displacement():
    """At a constant voltage the twin with every effect off settles where Eq. (1)'s static curve puts
    it (the twin's own mu, M and c). Its damping time 2M/c is 58 ms, so after 3 s the ringing is
    e^-52 of its start; what is left is the RK4 error, far below a nanometre."""
    target = 60e-6
    volts = float(model.static_voltage(target, TWIN.membrane))
    env = gym.make("DEAActuator-v0", plant="twin", randomize=False, task="sine-0.5hz", **ALL_OFF)
    env.reset(seed=0)
    action = np.array([voltage_to_action(volts)], dtype=np.float32)
    for _ in range(3000):
        _, _, terminated, _, info = env.step(action)
        assert not terminated
    drift = abs(info["voltage"] - volts) * 1.1e-8  # the float32 action's voltage, at most 11 nm/V of it
    assert info["x"] == pytest.approx(target, abs=1e-10 + drift)


def test_a_perfect_sensor_reads_the_true_displacement():
    sensor_off = {k: False for k in EFFECTS if k.startswith("sensor_")}
    env = gym.make("DEAActuator-v0", plant="twin", task="sine-5hz", randomize=False, **sensor_off)
    env.reset(seed=1)
    rng = np.random.default_rng(1)
    for _ in range(300):
        _, _, _, _, info = env.step(rng.uniform(-1.0, -0.2, size=1).astype(np.float32))
        assert info["x_meas"] == info["x"]


def test_the_vector_env_takes_the_options_and_matches_the_scalar_env():
    options = dict(viscoelastic=False, sensor_latency=False, dac=False)
    envs = gym.make_vec("DEAActuator-v0", num_envs=3, vectorization_mode="vector_entry_point", **options)
    obs, _ = envs.reset(seed=5)
    scalars = [gym.make("DEAActuator-v0", **options) for _ in range(3)]
    firsts = [env.reset(seed=5 + i)[0] for i, env in enumerate(scalars)]
    np.testing.assert_array_equal(obs, np.stack(firsts))
    rng = np.random.default_rng(5)
    for _ in range(200):
        actions = rng.uniform(-1.0, 0.0, size=(3, 1)).astype(np.float32)
        obs, rewards, _, _, _ = envs.step(actions)
        steps = [env.step(a) for env, a in zip(scalars, actions, strict=True)]
        np.testing.assert_allclose(obs, np.stack([s[0] for s in steps]), rtol=1e-12, atol=0)
        np.testing.assert_allclose(rewards, [s[1] for s in steps], rtol=1e-12, atol=0)


@pytest.mark.parametrize("value", ["no", 0, None, 1.0])
def test_an_option_that_is_not_a_bool_is_refused_by_name(value):
    with pytest.raises(ValueError, match=r"sensor_noise must be True \(the profile's own\) or False"):
        gym.make("DEAActuator-v0", sensor_noise=value)


def test_an_unknown_effect_is_refused_with_the_list():
    with pytest.raises(ValueError, match=r"unknown effects \['hysteresis'\]; the effects are \['viscoelastic'"):
        without_effects(TWIN, ["hysteresis"])


def test_the_env_has_one_keyword_per_effect():
    import inspect

    from dea_gym.envs.dea_actuator import DEAActuatorEnv

    keywords = {n for n, p in inspect.signature(DEAActuatorEnv).parameters.items() if p.kind is p.KEYWORD_ONLY}
    assert keywords == {*EFFECTS, "disturbance"}  # one switch per effect, and what happens during an episode
