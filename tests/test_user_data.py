"""A user's own data: reference trajectories (arrays, CSV files) and measurement files for
dea_gym.sysid. Each fault gets a clear ValueError naming the file (or argument) and the problem,
or a warning saying what was done."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dea_gym import sysid
from dea_gym.envs import DEAActuatorEnv
from dea_gym.hardware import Amplifier
from dea_gym.plant import PlantConfig
from dea_gym.tasks import PAPER_TASKS, Sinusoid, load_trajectory

UM = 1e-6


def _csv(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


def test_an_irregularly_sampled_reference_is_accepted_and_passes_through_its_samples():
    """Irregular times are fine for a reference (a spline joins the samples): the env's x_ref at
    each sample time is the sample."""
    times = np.array([0.0, 0.013, 0.05, 0.051, 0.2, 0.35])
    x = np.array([0.0, 10.0, 40.0, 41.0, 80.0, 30.0]) * UM
    env = DEAActuatorEnv(task=np.column_stack([times, x]), plant="nominal")
    _, info = env.reset(seed=0)
    refs = {0: info["x_ref"]}
    for k in range(1, 351):
        *_, info = env.step(np.array([-1.0]))
        refs[k] = info["x_ref"]
    np.testing.assert_allclose([refs[round(t * 1000)] for t in times], x, rtol=0, atol=1e-15)


def test_a_csv_reference_in_any_column_order_runs_in_the_env(tmp_path):
    path = _csv(tmp_path / "ref.csv", "displacement, note ,time\n0,a,0\n2e-5,b,0.1\n\n6e-5,c,0.2\n5e-5,d,0.3\n")
    task = load_trajectory(path)
    np.testing.assert_array_equal(task.times, [0.0, 0.1, 0.2, 0.3])
    np.testing.assert_array_equal(task.positions, [0.0, 2e-5, 6e-5, 5e-5])
    env = DEAActuatorEnv(task=path, plant="nominal")  # a pathlib.Path is read the same way
    assert env.max_episode_steps == 300 and np.array_equal(env.task.positions, task.positions)


GOOD = "time,displacement\n0,0\n0.1,2e-5\n0.2,4e-5\n"


@pytest.mark.parametrize(
    "text, message",
    [
        (
            "time,position\n0,0\n0.1,1e-5\n",
            r"missing column\(s\) \['displacement'\]; the header must name \['time', 'displacement'\]",
        ),
        ("", r"missing column\(s\) \['time', 'displacement'\]"),
        (
            "time,displacement\n",
            r"Sampled.times and positions must be 1-D arrays of one length >= 2; got shapes \(0,\)",
        ),
        ("time,displacement\n0,0\n0.1,nan\n0.2,0\n", "must be finite"),
        ("time,displacement\n0,0\n0.2,1e-5\n0.1,2e-5\n", "Sampled.times must be strictly increasing"),
        ("time,displacement\n0,0\n0.1,1e-5\n0.1,2e-5\n", "Sampled.times must be strictly increasing"),
        ("time,displacement\n0,0\n0.1,20\n0.2,40\n", r"Sampled.positions \(m\) must lie in \[-0.001, 0.001\]"),  # µm
        (
            "time,displacement\n0,0\n0.1,2e-5 um\n",
            r"row 3, column 'displacement': every value must be a number; got '2e-5 um'",
        ),
        ("time,displacement\n0,0\n0.1\n", r"row 3, column 'displacement': every value must be a number; got ''"),
        ("time,displacement\n1,0\n1.1,1e-5\n", "Sampled.times must start at 0 s"),
    ],
)
def test_a_bad_csv_reference_is_refused_naming_the_file(tmp_path, text, message):
    path = _csv(tmp_path / "ref.csv", text)
    with pytest.raises(ValueError, match=message) as err:
        DEAActuatorEnv(task=path)
    assert str(path) in str(err.value)


def test_a_binary_file_is_refused_naming_the_file(tmp_path):
    path = tmp_path / "ref.csv"
    path.write_bytes(b"\xff\xfe\x00garbage\x00")
    with pytest.raises(ValueError, match="must be a text CSV file with a header row") as err:
        load_trajectory(path)
    assert str(path) in str(err.value)


def test_a_reference_beyond_what_10_kV_holds_warns_and_runs():
    """900 um needs some 10.7 kV on the calibrated twin at equilibrium (10 kV holds 0.76 mm): a warning
    says so; the episode runs with the reference as given, with finite observations."""
    with pytest.warns(
        UserWarning,
        match=r"goes up to 900.0 um, where equilibrium needs 10\.[0-9]{2} kV, beyond the amplifier's 0-10 kV",
    ):
        env = DEAActuatorEnv(
            task=Sinusoid(duration=0.2, mean=500 * UM, amplitude=400 * UM, frequency=5.0), plant="twin", randomize=False
        )
    env.reset(seed=0)
    for _ in range(200):
        obs, reward, terminated, *_ = env.step(np.array([1.0]))
        assert np.all(np.isfinite(obs)) and np.isfinite(reward)
        if terminated:
            break


def test_a_reference_below_the_rest_position_warns():
    t = np.linspace(0.0, 0.1, 11)
    with pytest.warns(
        UserWarning, match=r"goes down to -5.0 um, below the rest position 0 um \(a voltage can only push\)"
    ):
        DEAActuatorEnv(task=np.column_stack([t, -5 * UM * np.sin(np.pi * t / 0.1)]), plant="nominal")


def test_a_smaller_amplifier_is_what_the_reach_check_uses():
    """The stair's 110 um needs 3.86 kV (the paper's step experiment's level, 3857 V)."""
    with pytest.warns(UserWarning, match=r"needs 3.86 kV, beyond the amplifier's 0-2 kV"):
        DEAActuatorEnv(task="stair", plant=PlantConfig(amplifier=Amplifier(v_max=2e3)))


def test_the_paper_tasks_are_in_reach_on_both_profiles(no_warnings):
    for plant in ("twin", "nominal"):
        for task in PAPER_TASKS:
            DEAActuatorEnv(task=task, plant=plant)


# -- measurement files for dea_gym.sysid -------------------------------------------------------


@pytest.mark.parametrize(
    "text, message",
    [
        ("", r"missing column\(s\) \['time', 'voltage', 'displacement'\]"),
        ("time,voltage,displacement\n", "must be columns of one length >= 3"),
        ("time,voltage,displacement\n0,0,0\n1e-3,1,inf\n2e-3,2,0\n", "displacement holds NaN or inf"),
        (
            "time,voltage,displacement\n0,0,0\n1e-3,1,0\n2e-3,2\n",
            r"row 4, column 'displacement': every value must be a number",
        ),
        (
            "time,voltage,displacement\n0,0,0\n1e-3,1,0.05\n2e-3,2,0.11\n",
            r"displacement must be in metres.*\(µm or mm\?\)",
        ),  # mm
        (
            "time,voltage,displacement\n0,0,0\n1e-3,1e6,0\n2e-3,2e6,0\n",
            r"voltage must be in volts, within \+-20000 V",
        ),  # mV
        ("time,voltage,displacement\n0,0,0\n1e-3,1,0\n1e-3,2,0\n", "time must be strictly increasing"),
    ],
)
def test_a_bad_measurement_file_is_refused_naming_the_file(tmp_path, text, message):
    path = _csv(tmp_path / "record.csv", text)
    with pytest.raises(ValueError, match=message) as err:
        sysid.load_record(path)
    assert str(path) in str(err.value)


@settings(max_examples=300)
@given(
    text=st.one_of(
        st.text(max_size=200),
        st.lists(
            st.lists(
                st.one_of(st.floats(), st.sampled_from(["", "x", "nan", "1e-3", " 0"])).map(str), min_size=2, max_size=4
            ),
            max_size=8,
        ).map(lambda rows: "time,voltage,displacement\n" + "\n".join(",".join(r) for r in rows)),
    )
)
def test_any_text_is_a_record_or_a_clear_error(tmp_path_factory, text):
    """Fuzzed file contents: ``load_record`` returns a finite Record or raises ValueError naming the file."""
    path = tmp_path_factory.mktemp("fuzz") / "record.csv"
    path.write_text(text, errors="surrogateescape")
    try:
        record = sysid.load_record(path)
    except ValueError as e:
        assert str(path) in str(e)
        return
    assert all(np.all(np.isfinite(a)) for a in (record.t, record.voltage, record.x))
