"""Fuzzed inputs to DEAActuator-v0 (hypothesis, the ``ci`` profile of ``conftest.py``: derandomised,
so every run draws the same cases).

Each case draws valid arguments and, in most cases, spoils one of them (an out-of-range or
non-finite value, a wrong type or shape). It must end one of two ways: a ``ValueError`` or
``TypeError`` whose message names the spoiled argument and says what it must be, or an env whose
observations are finite and inside the observation space, whose rewards and info are finite, whose
plant state is finite, and which terminates exactly when ``info["failure"]`` is set. Valid arguments
must never be refused; any other exception fails the test.
"""

from __future__ import annotations

import math
import re
import warnings
from functools import partial

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import event, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import dea_gym  # noqa: F401  registers the env
from dea_gym.envs import DEAActuatorEnv, failure_name
from dea_gym.hardware import DAC, Amplifier, Sensor, sensor_reading
from dea_gym.physics.params import MembraneParams
from dea_gym.plant import PROFILES, RANDOMIZABLE, PlantConfig
from dea_gym.tasks import PAPER_TASKS, Chirp, Multisine, Sinusoid, Stair, Triangle

SAYS_WHAT_IS_ALLOWED = re.compile(r"must|one of|allowed|takes none|unexpected keyword")
TRAJECTORY_NAMES = ("task", "Sampled", "Triangle", "Sinusoid", "Stair", "Multisine", "Chirp")
PLANT_NAMES = ("plant", "MembraneParams", "Amplifier", "Sensor", "PlantConfig", "DAC")


def assert_clear_error(e: Exception, names: tuple[str, ...]) -> None:
    """A ``ValueError``/``TypeError`` whose message names one of ``names`` and what it must be."""
    message = str(e)
    event(f"refused: {type(e).__name__}")
    assert any(name in message for name in names), f"the error names none of {names}: {message!r}"
    assert SAYS_WHAT_IS_ALLOWED.search(message), f"the error does not say what is allowed: {message!r}"


def assert_sound(env: gym.Env, obs, reward, terminated, info) -> None:
    """The invariants of every observation, reward and info, and of the plant behind them."""
    assert env.observation_space.contains(obs), obs
    assert np.all(np.isfinite(obs))
    assert isinstance(reward, float) and math.isfinite(reward)
    for key in ("t", "x", "x_meas", "x_ref", "voltage"):
        assert math.isfinite(info[key]), (key, info[key])
    plant = env.unwrapped.plant
    assert all(np.all(np.isfinite(s)) for s in plant.state) and np.all(np.isfinite(plant.voltage))
    assert terminated == (info["failure"] != 0)


def build(value):
    """A drawn value, built now if it was drawn as a constructor call (a trajectory, a plant)."""
    return value() if isinstance(value, partial) else value


def episode(env, seed: int, action_list) -> None:
    """Reset with ``seed`` and step ``action_list`` (valid actions), checking every result."""
    obs, info = env.reset(seed=seed)
    assert env.observation_space.contains(obs) and np.all(np.isfinite(obs)) and info["failure"] == 0
    for a in action_list:
        obs, reward, terminated, truncated, info = env.step(np.array([a], dtype=np.float32))
        assert_sound(env, obs, reward, terminated, info)
        if terminated or truncated:
            event(f"episode ended: {failure_name(info['failure']) or 'truncated'}")
            return
    event("episode ran all its steps")


# -- strategies: valid values ------------------------------------------------------------------


def unit(low: float, high: float):
    return st.floats(low, high, allow_nan=False, allow_infinity=False)


displacement = st.one_of(unit(-1e-3, 1e-3), st.sampled_from([0.0, 110e-6, 1e-3, -1e-3]))
amplitude = st.one_of(unit(0.0, 1e-3), st.sampled_from([0.0, 55e-6, 1e-3]))
frequency = st.one_of(unit(0.01, 1000.0), st.sampled_from([1000.0, 63.3]))
duration = st.one_of(unit(0.01, 0.5), st.sampled_from([1e-6, 0.05]))
phase = unit(-10.0, 10.0)


@st.composite
def valid_trajectories(draw):
    """A built-in trajectory, parameters inside their documented ranges (a ``partial``, built in the test)."""
    kind = draw(st.sampled_from(["triangle", "sinusoid", "stair", "multisine", "chirp"]))
    d = draw(duration)
    if kind == "triangle":
        return partial(
            Triangle, duration=d, low=draw(displacement), high=draw(displacement), period=draw(unit(1e-3, 10.0))
        )
    if kind == "sinusoid":
        return partial(
            Sinusoid,
            duration=d,
            mean=draw(displacement),
            amplitude=draw(amplitude),
            frequency=draw(frequency),
            phase=draw(phase),
        )
    if kind == "stair":
        return partial(
            Stair, levels=tuple(draw(st.lists(displacement, min_size=1, max_size=4))), hold=draw(unit(1e-3, 0.2))
        )
    if kind == "multisine":
        n = draw(st.integers(1, 3))
        return partial(
            Multisine,
            duration=d,
            mean=draw(displacement),
            amplitudes=tuple(draw(amplitude) / n for _ in range(n)),
            frequencies=tuple(draw(frequency) for _ in range(n)),
            phases=tuple(draw(phase) for _ in range(n)),
        )
    return partial(
        Chirp, duration=d, mean=draw(displacement), amplitude=draw(amplitude), f0=draw(frequency), f1=draw(frequency)
    )


@st.composite
def valid_samples(draw):
    """A user's ``(n, 2)`` array of (time s from 0, increasing, regular or not; displacement m)."""
    n = draw(st.integers(2, 40))
    if draw(st.booleans()):
        times = np.arange(n) * draw(st.sampled_from([1e-6, 1e-3, 0.01, 0.1]))
    else:
        steps = draw(hnp.arrays(np.float64, n - 1, elements=unit(1e-6, 0.05)))
        times = np.concatenate([[0.0], np.cumsum(steps)])
    positions = draw(hnp.arrays(np.float64, n, elements=st.one_of(unit(0.0, 110e-6), displacement)))
    return np.column_stack([times, positions])


scale = st.one_of(unit(1e-3, 10.0), st.sampled_from([1e-3, 0.5, 1.0, 10.0]))
prestretch_scale = unit(0.55, 2.0)
"""Scales a prestretch of 2 (the profiles') to one above 1, which every membrane needs."""


@st.composite
def valid_randomize(draw):
    """``True``, ``False``, ``None`` or ranges (a prestretch is never scaled down: the plant may have one near 1)."""
    choice = draw(st.sampled_from(["bool", "none", "dict"]))
    if choice != "dict":
        return None if choice == "none" else draw(st.booleans())
    fields = draw(st.lists(st.sampled_from(RANDOMIZABLE), unique=True, max_size=5))
    ranges = {}
    for name in fields:
        low, high = sorted(draw(unit(1.0, 2.0) if name.startswith("prestretch") else scale) for _ in range(2))
        ranges[name] = (low, high)
    return ranges


@st.composite
def valid_plants(draw):
    """A ``PlantConfig`` around a profile: every membrane value scaled by 0.3-3 (prestretch by 0.55-2),
    drawn amplifier, sensor, breakdown field and substeps (a ``partial``, built in the test)."""
    base = PROFILES[draw(st.sampled_from(sorted(PROFILES)))]
    m = base.membrane
    f = lambda: draw(unit(0.3, 3.0))  # noqa: E731
    membrane = m.replace(
        L1=m.L1 * f(),
        L2=m.L2 * f(),
        H=m.H * f(),
        mu=m.mu * f(),
        eps=m.eps * f(),
        M=m.M * f(),
        c=m.c * f(),
        prestretch1=m.prestretch1 * draw(prestretch_scale),
        prestretch2=m.prestretch2 * draw(prestretch_scale),
        visco_mu=tuple(v * f() for v in m.visco_mu),
        visco_tau=tuple(v * f() for v in m.visco_tau),
    )
    return partial(
        PlantConfig,
        membrane=membrane,
        dac=base.dac,
        amplifier=Amplifier(
            bandwidth=draw(st.sampled_from([math.inf, 10.0, 1e3, 1e7])),
            v_max=draw(st.sampled_from([10e3, 1e3, 50e3])),
            slew_rate=draw(st.sampled_from([math.inf, 150e6, 1e3])),
        ),
        sensor=Sensor(
            noise=draw(st.sampled_from([0.0, 1e-7, 1e-5])),
            resolution=draw(st.sampled_from([0.0, 1e-7])),
            latency=draw(st.sampled_from([0, 2, 100])),
        ),
        breakdown_field=draw(st.sampled_from([math.inf, 90e6, 30e6, 1e6])),
        substeps=draw(st.sampled_from([1, 4, 8])),
    )


VALID = {
    "task": st.one_of(st.sampled_from([*PAPER_TASKS, "train"]), valid_trajectories(), valid_samples()),
    "plant": st.one_of(st.sampled_from(sorted(PROFILES)), valid_plants()),
    "dt": st.one_of(st.sampled_from([1e-3, 1e-3, 1e-2, 1e-6, np.float32(1e-3), 2e-3]), unit(1e-6, 1e-2)),
    "randomize": valid_randomize(),
    "render_mode": st.sampled_from([None, "rgb_array"]),
}


# -- strategies: spoiled values ----------------------------------------------------------------

junk = st.one_of(
    st.none(),
    st.booleans(),
    st.text(max_size=5),
    st.binary(max_size=3),
    st.just(object()),
    st.lists(st.integers(), max_size=2),
    st.dictionaries(st.text(max_size=2), st.integers(), max_size=2),
    st.complex_numbers(max_magnitude=10),
)
"""Values of the wrong type for any argument."""
junk_not_none = st.one_of(
    st.booleans(), st.text(max_size=5), st.binary(max_size=3), st.just(object()), st.lists(st.integers(), max_size=2)
)

any_float = st.floats(allow_nan=True, allow_infinity=True)
bad_number = st.one_of(st.sampled_from([0.0, -1.0, math.nan, math.inf, -math.inf, 1e300, 5e-324]), any_float)


@st.composite
def spoiled_trajectories(draw):
    """A built-in trajectory with one parameter spoiled."""
    good = draw(valid_trajectories())
    name = draw(st.sampled_from(sorted(good.keywords)))
    value = good.keywords[name]
    spoiled = (
        draw(st.one_of(bad_number, junk, st.just(50.0)))
        if not isinstance(value, tuple)
        else tuple(draw(st.lists(st.one_of(bad_number, st.just(1.0)), min_size=1, max_size=3)))
    )
    return partial(good.func, **{**good.keywords, name: spoiled})


@st.composite
def spoiled_samples(draw):
    """A user's array with a fault: unsorted, repeated or far too close times, NaN or inf, a time
    not starting at 0, far too long, in µm, too few rows or the wrong shape."""
    samples = draw(valid_samples())
    fault = draw(
        st.sampled_from(
            ["unsorted", "repeated", "close", "nan", "inf", "start", "long", "micrometres", "one-row", "shape"]
        )
    )
    t, x = samples[:, 0].copy(), samples[:, 1].copy()
    i = draw(st.integers(1, len(t) - 1))
    if fault == "unsorted":
        t[[i - 1, i]] = t[[i, i - 1]]
    elif fault == "repeated":
        t[i] = t[i - 1]
    elif fault == "close":
        t[i:] -= (t[i] - t[i - 1]) * (1.0 - 1e-300)
    elif fault in ("nan", "inf"):
        (t if draw(st.booleans()) else x)[i] = math.nan if fault == "nan" else math.inf
    elif fault == "start":
        t += 0.5
    elif fault == "long":
        t *= 1e306
    elif fault == "micrometres":
        x = x * 1e6 + 1e-3
    elif fault == "one-row":
        return samples[:1]
    else:
        return draw(
            hnp.arrays(np.float64, st.sampled_from([(3,), (3, 3), (2, 2, 2), (0, 2), ()]), elements=unit(0, 1e-4))
        )
    return np.column_stack([t, x])


@st.composite
def spoiled_randomize(draw):
    fault = draw(st.sampled_from(["field", "order", "range", "pair", "prestretch", "type"]))
    if fault == "type":
        return draw(
            st.one_of(st.text(max_size=3), st.integers(), st.lists(st.integers(), max_size=2), st.just(object()))
        )
    name = draw(st.sampled_from(RANDOMIZABLE))
    if fault == "field":
        return {draw(st.text(max_size=4).filter(lambda s: s not in RANDOMIZABLE)): (0.9, 1.1)}
    if fault == "order":
        return {name: (1.1, 0.9)}
    if fault == "range":
        return {name: (draw(st.one_of(bad_number, st.just(10.5))), draw(st.one_of(bad_number, st.just(10.5))))}
    if fault == "pair":
        return {name: draw(st.one_of(st.tuples(scale), st.tuples(scale, scale, scale), scale, junk))}
    return {"prestretch1": (0.3, 0.4)}


@st.composite
def spoiled_plants(draw):
    """A plant with one field spoiled: a membrane value, the amplifier, the sensor, the breakdown
    field or the substeps."""
    good = draw(valid_plants())
    m = good.keywords["membrane"]
    part = draw(st.sampled_from(["membrane", "amplifier", "sensor", "dac", "batch", "config"]))
    bad = draw(st.one_of(bad_number, junk))
    if part == "dac":
        name = draw(st.sampled_from(["bits", "span"]))
        bad = draw(st.one_of(bad_number, junk, st.sampled_from([0, 33, 2.5, 1e-4])))
        return partial(lambda: good(dac=DAC(**{name: bad})))
    if part == "batch":  # array fields: a batch of plants, for the vector env only
        mu, M = draw(st.sampled_from([((1.0, 1.1), (1.0, 1.1)), ((1.0, 1.1), (1.0, 1.1, 1.2))]))
        return partial(lambda: good(membrane=m.replace(mu=m.mu * np.array(mu), M=m.M * np.array(M))))
    if part == "membrane":
        name = draw(
            st.sampled_from(
                [
                    "L1",
                    "L2",
                    "H",
                    "mu",
                    "eps",
                    "M",
                    "c",
                    "prestretch1",
                    "prestretch2",
                    "gent_jm",
                    "visco_mu",
                    "visco_tau",
                ]
            )
        )
        return partial(lambda: good(membrane=m.replace(**{name: bad})))
    if part == "amplifier":
        name = draw(st.sampled_from(["gain", "v_max", "bandwidth", "slew_rate"]))
        return partial(lambda: good(amplifier=Amplifier(**{name: bad})))
    if part == "sensor":
        name = draw(st.sampled_from(["noise", "resolution", "latency"]))
        bad = draw(st.one_of(bad_number, junk, st.sampled_from([101, 2.5, 1e-2])))
        return partial(lambda: good(sensor=Sensor(**{name: bad})))
    name = draw(st.sampled_from(["breakdown_field", "substeps"]))
    return partial(good, **{name: draw(st.one_of(bad_number, junk, st.sampled_from([0, 1001, 2.5])))})


SPOILED = {
    "task": st.one_of(
        st.sampled_from(["", "Train", "sine", "circle"]), spoiled_trajectories(), spoiled_samples(), junk
    ),
    "plant": st.one_of(st.sampled_from(["", "steel", "Twin"]), spoiled_plants(), junk),
    "dt": st.one_of(bad_number, st.sampled_from([1e-2 + 1e-12, 5e-7, 1, "1e-3", True]), junk),
    "randomize": spoiled_randomize(),
    "render_mode": st.one_of(st.sampled_from(["ascii", "human "]), junk_not_none),
}
NAMES = {
    "task": TRAJECTORY_NAMES,
    "plant": PLANT_NAMES,
    "dt": ("dt",),
    "randomize": ("randomize",),
    "render_mode": ("render_mode",),
}


@st.composite
def constructor_arguments(draw):
    """``(spoiled argument or None, kwargs)``: valid kwargs, with one spoiled in 5 cases of 8."""
    spoiled = draw(st.sampled_from([None, None, None, *VALID]))
    kwargs = {name: draw(SPOILED[name] if name == spoiled else strategy) for name, strategy in VALID.items()}
    return spoiled, kwargs


valid_actions = st.lists(
    st.one_of(unit(-1.0, 1.0), st.sampled_from([1.0, 1.0, -1.0, 5.0, 1e30])), min_size=1, max_size=40
)
"""Valid actions, full voltage often (the failure path)."""

actions = st.one_of(
    unit(-2.0, 2.0),
    any_float,
    st.sampled_from(
        [1e308, -1e308, 10**400, -(10**400), np.float32(np.inf), np.float16(np.nan), "0.5", b"1", 1j, None]
    ),
    st.integers(-(10**30), 10**30),
    hnp.arrays(
        st.sampled_from([np.float16, np.float32, np.float64, np.int8, np.int64, np.uint8, np.bool_, np.complex64]),
        st.sampled_from([(), (1,), (2,), (1, 1), (0,)]),
    ),
    hnp.arrays(np.float64, (1,), elements=any_float),
    st.lists(any_float, max_size=2),
    junk,
)
"""Actions of every kind: any float (NaN, +-inf, huge), huge integers, arrays of many dtypes and
shapes, strings, complex numbers, ``None``."""

seeds = st.one_of(st.none(), st.integers(0, 2**64), st.sampled_from([-1, 1.5, "0", np.int64(3), True, [0]]))
options = st.one_of(
    st.none(),
    st.just({}),
    st.dictionaries(st.one_of(st.text(max_size=3), st.integers()), st.integers(), max_size=2),
    junk,
)


# -- tests -------------------------------------------------------------------------------------


@pytest.mark.slow
@settings(max_examples=2000)
@given(case=constructor_arguments(), use_gym_make=st.booleans(), seed=st.integers(0, 2**32), action_list=valid_actions)
def test_constructor_arguments(case, use_gym_make, seed, action_list):
    """Random constructor arguments, one spoiled or none: a clear error naming the spoiled one, or
    an env that stays sound for up to 40 steps."""
    spoiled, kwargs = case
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # warnings (an unreachable reference, Gymnasium's checker) are allowed
        try:
            kwargs = {name: build(value) for name, value in kwargs.items()}
            env = gym.make("DEAActuator-v0", **kwargs) if use_gym_make else DEAActuatorEnv(**kwargs)
        except (ValueError, TypeError) as e:
            assert spoiled is not None, f"valid arguments refused: {e}"
            assert_clear_error(e, NAMES[spoiled])
            return
        event("constructed" if spoiled is None else f"constructed with a spoiled {spoiled} (accepted)")
        episode(env, seed, action_list)


@pytest.mark.slow
@settings(max_examples=500)
@given(
    plant=valid_plants(),
    task=st.sampled_from(["sine-5hz", "stair", "train"]),
    seed=st.integers(0, 2**32),
    action_list=valid_actions,
)
def test_plant_configurations(plant, task, seed, action_list):
    """A user's plant (membrane, amplifier, sensor, breakdown field drawn): sound steps, failures included."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # a 1 kV amplifier cannot reach the task: a warning, allowed
        env = DEAActuatorEnv(task=task, plant=plant(), randomize=False)
    episode(env, seed, action_list)


@pytest.fixture(scope="module")
def envs():
    return {name: gym.make("DEAActuator-v0", plant=name) for name in ("twin", "nominal")}


@pytest.mark.slow
@settings(max_examples=1000)
@given(
    plant=st.sampled_from(["twin", "nominal"]),
    seed=st.integers(0, 2**32),
    action_list=st.lists(actions, min_size=1, max_size=30),
)
def test_actions(envs, plant, seed, action_list):
    """Any action: a clear error (the env state untouched, the next valid action steps), or a sound step."""
    env = envs[plant]
    env.reset(seed=seed)
    for a in action_list:
        before = np.array(env.unwrapped.plant.state, dtype=float)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # Gymnasium's passive checker warns about out-of-space actions
            try:
                result = env.step(a)
            except (ValueError, TypeError) as e:
                assert_clear_error(e, ("action",))
                assert np.array_equal(np.asarray(env.unwrapped.plant.state, dtype=float), before)
                continue
        obs, reward, terminated, truncated, info = result
        assert_sound(env, obs, reward, terminated, info)
        if terminated or truncated:
            env.reset(seed=seed)


@settings(max_examples=500)
@given(seed=seeds, options=options)
def test_reset_arguments(envs, seed, options):
    """Any seed and options: a clear error, or a sound first observation."""
    env = envs["twin"]
    try:
        obs, info = env.reset(seed=seed, options=options)
    except (ValueError, TypeError) as e:
        assert_clear_error(e, ("seed", "options"))
        return
    assert env.observation_space.contains(obs) and np.all(np.isfinite(obs)) and info["failure"] == 0


@pytest.fixture(scope="module")
def vector_env():
    return gym.make_vec("DEAActuator-v0", num_envs=3, vectorization_mode="vector_entry_point")


@settings(max_examples=400)
@given(
    seed=seeds,
    mask=st.one_of(st.none(), hnp.arrays(st.sampled_from([np.bool_, np.int64]), st.sampled_from([(3,), (2,)])), junk),
    action_list=st.lists(
        st.one_of(
            hnp.arrays(np.float64, st.sampled_from([(3,), (3, 1), (2,), (3, 2), ()]), elements=any_float),
            hnp.arrays(np.float64, (3, 1), elements=unit(-3.0, 3.0)),
            junk,
            any_float,
        ),
        min_size=1,
        max_size=10,
    ),
)
def test_vector_env_inputs(vector_env, seed, mask, action_list):
    """The vector env: any seed, reset mask and batch of actions give a clear error or sound arrays."""
    envs = vector_env
    try:
        envs.reset(seed=seed, options=None if mask is None else {"reset_mask": mask})
    except (ValueError, TypeError) as e:
        assert_clear_error(e, ("seed", "options", "reset_mask"))
        envs.reset(seed=0)
    for a in action_list:
        try:
            obs, reward, terminated, truncated, info = envs.step(a)
        except (ValueError, TypeError) as e:
            assert_clear_error(e, ("actions",))
            continue
        assert envs.observation_space.contains(obs) and np.all(np.isfinite(obs)) and np.all(np.isfinite(reward))
        assert np.all(np.isfinite(envs.plant.state)) and np.array_equal(terminated, info["failure"] != 0)


def _batch_plant():
    m = PROFILES["nominal"].membrane
    return PlantConfig(membrane=m.replace(mu=m.mu * np.array([1.0, 1.1])))


@pytest.mark.parametrize(
    "make, message",
    [
        (lambda: DEAActuatorEnv(dt=5e-324), r"dt must be a number of seconds in \[1e-06, 0.01\]"),
        (
            lambda: DEAActuatorEnv(task=Multisine(duration=1.0, amplitudes=(math.inf,))),
            r"Multisine.amplitudes must lie in \[0, 0.001\]",
        ),
        (lambda: DEAActuatorEnv(task=Sinusoid(duration=1.0, phase=math.nan)), r"Sinusoid.phase \(rad\) must lie in"),
        (
            lambda: DEAActuatorEnv(task=Chirp(duration=1.0, amplitude=math.nan)),
            r"Chirp.amplitude must lie in \[0, 0.001\]",
        ),
        (
            lambda: DEAActuatorEnv(task=np.array([[0.0, 0.0], [1e-300, 1e-4]])),
            r"Sampled.times must be strictly increasing, by at least 1e-06 s",
        ),
        (
            lambda: DEAActuatorEnv(task=np.array([[0.0, 0.0], [1e308, 0.0]])),
            r"Sampled.times \(s\), the last must lie in \(0, 3600\]",
        ),
        (
            lambda: DEAActuatorEnv(randomize={"prestretch1": (0.3, 0.4)}),
            r"randomize: the plant at the low ends .*MembraneParams.prestretch1 must lie in \(1, inf\)",
        ),
        (
            lambda: DEAActuatorEnv(plant=_batch_plant()),
            r"plant must be one plant \(scalar fields\); got a batch of shape \(2,\)",
        ),
        (lambda: MembraneParams(mu=[1.0]), r"MembraneParams.mu must be a real number"),
        (
            lambda: MembraneParams(mu=np.ones(2), M=np.ones(3)),
            r"MembraneParams fields must be numbers or arrays of one shape",
        ),
        (
            lambda: MembraneParams(visco_mu=5.0, visco_tau=1.0),
            r"MembraneParams.visco_mu and visco_tau must be sequences",
        ),
        (lambda: Amplifier(gain=5e-324), r"Amplifier.gain must lie in \[0.001, 1e\+06\]"),
        (lambda: Stair(levels=("a",)), r"Stair.levels must be a sequence of displacements"),
    ],
)
def test_holes_the_fuzzer_found_stay_closed(make, message):
    """Each of these once escaped as another exception or as NaN observations."""
    with pytest.raises(ValueError, match=message):
        make()


@pytest.mark.parametrize("action", [10**400, "0.5", b"1", 1j, np.array([1 + 0j])])
def test_actions_the_fuzzer_found_are_refused(action):
    """A huge integer raised OverflowError; strings and complex numbers were silently converted."""
    env = DEAActuatorEnv(plant="nominal")
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action must be a finite real number"):
        env.step(action)


@pytest.mark.parametrize(
    "kwargs, error, message",
    [
        ({"options": 5}, TypeError, "reset options must be None or a dict"),
        ({"options": {1: 2, "a": 3}}, ValueError, r"reset options: DEAActuator-v0 takes none; got keys \[1, 'a'\]"),
        ({"seed": -1}, ValueError, "seed must be None or an integer >= 0"),
        ({"seed": 1.5}, ValueError, "seed must be None or an integer >= 0"),
    ],
)
def test_reset_arguments_the_fuzzer_found_are_refused(kwargs, error, message):
    """A non-dict reset option raised a bare TypeError ('int' object is not iterable), a bad seed
    Gymnasium's own Error."""
    with pytest.raises(error, match=message):
        DEAActuatorEnv(plant="nominal").reset(**kwargs)


def test_sensor_reads_a_displacement_beyond_its_rounding_range():
    """``round(x / resolution)`` overflowed for a displacement near float range (a diverged user plant)."""
    sensor = Sensor(resolution=1e-7)

    def read(x):
        return sensor_reading(x, np.random.default_rng(0), sensor.noise, sensor.resolution, sensor.offset)

    assert read(1e305) == 1e305
    assert read(np.array([1e305, 1.23e-6])).tolist() == [1e305, 1.2e-6]
