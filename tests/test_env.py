"""DEAActuator-v0 against Gymnasium's and stable-baselines3's checkers, determinism and bad input."""

import pickle
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env, data_equivalence

import dea_gym  # noqa: F401  registers the env
from dea_gym.envs import DEAActuatorEnv
from dea_gym.hardware import V_MAX
from dea_gym.tasks import PAPER_TASKS, Sinusoid


def test_gymnasium_check_env_passes_without_warnings(no_warnings):
    check_env(gym.make("DEAActuator-v0").unwrapped, skip_render_check=False)


def test_sb3_check_env_passes_without_warnings():
    sb3_checker = pytest.importorskip("stable_baselines3.common.env_checker")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sb3_checker.check_env(gym.make("DEAActuator-v0"), warn=True)


@pytest.mark.parametrize("task, steps", [("sine-5hz", 2000), ("train", 3000)])
def test_time_limit_truncates_at_the_end_of_the_reference(task, steps):
    env = gym.make("DEAActuator-v0", task=task, plant="nominal")
    env.reset(seed=0)
    for k in range(1, steps + 1):
        _, _, terminated, truncated, info = env.step(env.action_space.sample())
        assert not terminated
        assert truncated == (k == steps)
    assert info["t"] == pytest.approx(steps * 1e-3)


def _rollout(env, seed, n=300):
    rng = np.random.default_rng(seed)
    out = [env.reset(seed=seed)]
    for _ in range(n):
        out.append(env.step(rng.uniform(-1, 1, size=1).astype(np.float32)))
    return out


def test_exact_rollout_determinism():
    """As Gymnasium's tests/envs/test_envs.py: two envs, one seed, identical rollouts."""
    a = _rollout(gym.make("DEAActuator-v0", randomize=True), seed=7)
    b = _rollout(gym.make("DEAActuator-v0", randomize=True), seed=7)
    assert data_equivalence(a, b, exact=True)
    c = _rollout(gym.make("DEAActuator-v0", randomize=True), seed=8)
    assert not data_equivalence(a, c)


def test_pickle_round_trip():
    env = gym.make("DEAActuator-v0", task="sine-5hz")
    env.reset(seed=3)
    for _ in range(50):
        env.step(np.array([0.2], dtype=np.float32))
    clone = pickle.loads(pickle.dumps(env))
    for _ in range(50):
        action = np.array([0.3], dtype=np.float32)
        assert data_equivalence(env.step(action), clone.step(action), exact=True)


def test_step_types_and_info_units():
    env = gym.make("DEAActuator-v0", task="sine-0.5hz", plant="nominal")
    obs, info = env.reset(seed=0)
    assert obs.dtype == np.float32 and env.observation_space.contains(obs)
    assert set(info) >= {"t", "x", "x_meas", "x_ref", "voltage"}
    obs, reward, terminated, truncated, info = env.step(np.array([0.0], dtype=np.float32))
    assert type(reward) is float and type(terminated) is bool and type(truncated) is bool
    assert info["t"] == pytest.approx(1e-3)
    assert info["voltage"] == pytest.approx(V_MAX / 2)
    assert 0.0 < info["x"] < 1e-3  # metres: 5 kV moves the mass by micrometres, not metres
    assert info["x_ref"] == pytest.approx(PAPER_TASKS["sine-0.5hz"].position(1e-3))


def test_action_voltage_mapping_round_trips():
    env = DEAActuatorEnv()
    volts = np.array([0.0, 1234.5, 5000.0, V_MAX])
    np.testing.assert_allclose(env.action_to_voltage(env.voltage_to_action(volts)), volts)
    assert env.action_to_voltage(-1.0) == 0.0 and env.action_to_voltage(1.0) == V_MAX


def test_out_of_range_action_is_clipped():
    env = gym.make("DEAActuator-v0", plant="nominal")
    env.reset(seed=0)
    *_, info = env.step(np.array([7.0], dtype=np.float32))
    assert info["voltage"] == V_MAX
    *_, info = env.step(np.array([-3.0], dtype=np.float32))
    assert info["voltage"] == 0.0


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_action_raises(bad):
    env = DEAActuatorEnv()
    env.reset(seed=0)
    with pytest.raises(ValueError, match=f"action must be finite; got {bad}"):
        env.step(np.array([bad], dtype=np.float32))


@pytest.mark.parametrize("bad", [np.zeros(2), np.zeros((1, 1, 2)), np.zeros(0), "a string"])
def test_wrong_shaped_action_raises(bad):
    env = DEAActuatorEnv()
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action must"):
        env.step(bad)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"dt": 0.0}, r"dt must be a number of seconds in \[1e-06, 0.01\]"),
        ({"dt": -1e-3}, r"dt must be a number of seconds in \[1e-06, 0.01\]"),
        ({"dt": 0.02}, r"dt must be a number of seconds in \[1e-06, 0.01\]"),
        ({"dt": 5e-324}, r"dt must be a number of seconds in \[1e-06, 0.01\]"),
        ({"task": "circle"}, r"task must be one of \["),
        ({"plant": "steel"}, r"plant must be one of \["),
        ({"randomize": {"mass": (0.9, 1.1)}}, r"unknown field 'mass'"),
        ({"randomize": {"mu": (1.1, 0.9)}}, r"randomize\['mu'\] high must lie in \[1.1, 10\]"),
        ({"task": np.zeros((3, 3))}, r"array of shape \(n, 2\)"),
        ({"render_mode": "ascii"}, r"render_mode must be None or one of"),
    ],
)
def test_invalid_constructor_arguments_raise(kwargs, message):
    with pytest.raises(ValueError, match=message):
        DEAActuatorEnv(**kwargs)


def test_unknown_reset_options_raise():
    with pytest.raises(ValueError, match="reset options"):
        DEAActuatorEnv().reset(seed=0, options={"x0": 1.0})


def test_user_trajectory_from_samples():
    t = np.linspace(0.0, 0.5, 51)
    env = DEAActuatorEnv(task=np.column_stack([t, 40e-6 * t]))
    assert env.max_episode_steps == 500
    _, info = env.reset(seed=0)
    for _ in range(250):
        *_, info = env.step(np.array([-1.0]))
    assert info["x_ref"] == pytest.approx(40e-6 * 0.25, rel=1e-9)


def test_user_trajectory_in_micrometres_is_caught():
    t = np.linspace(0.0, 1.0, 11)
    with pytest.raises(ValueError, match=r"Sampled.positions \(m\) must lie in \[-0.001, 0.001\]"):
        DEAActuatorEnv(task=np.column_stack([t, 50.0 * t]))


def test_train_task_is_drawn_from_np_random():
    env = DEAActuatorEnv(task="train")
    env.reset(seed=1)
    first = env.task
    env.reset(seed=1)
    assert env.task == first
    env.reset(seed=2)
    assert env.task != first


def test_randomized_plant_is_drawn_from_np_random():
    env = DEAActuatorEnv(plant="nominal", randomize=True)
    env.reset(seed=5)
    a = env.plant.membrane
    env.reset(seed=5)
    assert env.plant.membrane == a
    env.reset(seed=6)
    assert env.plant.membrane != a
    assert 0.9 <= env.plant.membrane.mu / 562.01e3 <= 1.1
    assert DEAActuatorEnv(plant="nominal", randomize=False).plant.membrane.mu == 562.01e3


def test_a_plant_draw_scales_each_value_by_one_uniform_draw_in_a_fixed_order():
    """``Randomization.sample`` against a draw typed out: one ``rng.uniform(low, high)`` per scaled
    value, in ``RANDOMIZABLE``'s order (each branch on its own), the value times its factor; and
    the batch form (a column per draw) gives each draw's values."""
    from dea_gym.plant import RANDOMIZABLE, Randomization, get_profile

    twin, randomization = get_profile("twin"), Randomization()
    drawn = randomization.sample(twin, np.random.default_rng(11))
    rng, expected = np.random.default_rng(11), {}
    for name in RANDOMIZABLE:
        if name in randomization.ranges:
            low, high = randomization.ranges[name]
            count = twin.membrane.n_branches if name.startswith("visco") else 1
            expected[name] = [rng.uniform(low, high) for _ in range(count)]
    m = twin.membrane
    assert drawn.membrane.mu == m.mu * expected["mu"][0] and drawn.membrane.c == m.c * expected["c"][0]
    assert drawn.membrane.visco_tau == tuple(t * f for t, f in zip(m.visco_tau, expected["visco_tau"], strict=True))
    assert drawn.sensor.noise == twin.sensor.noise * expected["sensor_noise"][0]
    assert drawn.amplifier.bandwidth == twin.amplifier.bandwidth * expected["amp_bandwidth"][0]
    assert type(drawn.membrane.mu) is float  # one plant keeps Python floats
    columns = np.column_stack([randomization.draw(twin, np.random.default_rng(s)) for s in (11, 12)])
    batch = randomization.apply(twin, columns)
    assert batch.membrane.mu[0] == drawn.membrane.mu and batch.membrane.visco_mu[2][0] == drawn.membrane.visco_mu[2]
    assert batch.membrane.mu[1] == randomization.sample(twin, np.random.default_rng(12)).membrane.mu


def test_an_unchecked_draw_is_the_checked_one():
    """The envs' resets build their plants with ``apply(checked=False)``: for draws of one plant and
    of a batch, on every twin, every field (the derived ``G`` and ``gent`` too) is the one the
    checked path gives, and a check of the result passes."""
    from dataclasses import fields

    from dea_gym.plant import TWIN_MEMBERS, Randomization, get_profile

    def same(a, b) -> bool:
        if hasattr(a, "__dataclass_fields__"):
            return type(a) is type(b) and all(same(getattr(a, f.name), getattr(b, f.name)) for f in fields(a))
        if isinstance(a, tuple):
            return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b, strict=True))
        return type(a) is type(b) and np.array_equal(a, b)

    randomization = Randomization()
    for member in TWIN_MEMBERS:
        config = get_profile(member)
        randomization.check(config)
        draws = [randomization.draw(config, np.random.default_rng(s)) for s in range(4)]
        for factors in (draws[0], np.column_stack(draws)):
            checked = randomization.apply(config, factors)
            unchecked = randomization.apply(config, factors, checked=False)
            assert same(unchecked, checked)  # fields() lists the derived G and gent too
    assert not same(randomization.apply(config, draws[0]), randomization.apply(config, draws[1]))


def test_rgb_array_render_shows_a_plot():
    env = gym.make("DEAActuator-v0", task=Sinusoid(duration=0.2, frequency=5.0), render_mode="rgb_array")
    env.reset(seed=0)
    for _ in range(100):
        env.step(np.array([0.0], dtype=np.float32))
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    assert frame.std() > 10  # something is drawn, not a blank canvas
    env.close()


def test_observation_is_finite_and_clipped_under_full_voltage():
    env = gym.make("DEAActuator-v0", task="stair")
    obs, _ = env.reset(seed=0)
    for _ in range(2000):
        obs, reward, terminated, truncated, info = env.step(np.array([1.0], dtype=np.float32))
        assert np.all(np.isfinite(obs)) and env.observation_space.contains(obs)
        assert np.isfinite(reward) and -101.0 <= reward <= 0.0


@pytest.mark.parametrize("dt", [1e-3, 5e-4, 7e-4])
def test_observed_references_are_the_trajectory_at_now_and_the_preview_times(dt):
    """The rows the observations read, whichever layout their window has (previews as later samples
    of one sequence when they fall on the period grid, as at 1 and 0.5 ms; a row of their own at
    0.7 ms), against the trajectory evaluated at k dt + offset directly. The grid layout computes
    (k + j) dt instead of k dt + j dt: the times differ by an ulp (~1e-19 s here), so the positions
    by far less than 1e-15 m at these slopes (< 0.01 m/s)."""
    from dea_gym.envs.dea_actuator import REFERENCE_OFFSETS, reference_layout, reference_rows

    task = PAPER_TASKS["sine-5hz"]
    start, n = 1234, 300
    direct = task.position((start + np.arange(n))[:, None] * dt + REFERENCE_OFFSETS)
    rows = reference_rows(task, start, n, dt)
    assert reference_layout(dt)[0] == (7 if dt == 7e-4 else 1)
    np.testing.assert_allclose(rows, direct, rtol=0, atol=1e-15)
    assert np.array_equal(rows[:, 0], direct[:, 0])  # the reference now is the same number


def test_public_params_are_what_an_agent_is_told():
    """The env's public model is the one ``run_episode`` tells an agent (``profile_model``): the
    paper's parameters on the paper's rig, whatever the hidden truth of the profile."""
    from dea_gym.physics.params import PAPER
    from dea_gym.plant import profile_model

    for plant in ("twin", "twin-offset", "nominal"):
        env = DEAActuatorEnv(plant=plant)
        assert env.public_params == profile_model(plant) == PAPER
        assert env.plant.membrane != PAPER or plant == "nominal"
