"""Your own actuator (``dea-gym calibrate``): the rig file, the record files, the profile file as a
plant everywhere a profile name is, and the fit on a hidden plant unlike the paper's."""

from __future__ import annotations

import hashlib
import json
import math
import os
import re
import shlex
import textwrap
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import tomllib
from hypothesis import given, settings
from hypothesis import strategies as st

import dea_gym  # noqa: F401
from baselines import Feedforward
from dea_gym import cli
from dea_gym.benchmark import BenchmarkSpec
from dea_gym.calibration import calibrate, read_records, read_rig, write_template
from dea_gym.calibration.records import TEMPLATE_SIGNALS, record_simulated_rig
from dea_gym.calibration.rig import EXAMPLE
from dea_gym.evaluation import run_episode
from dea_gym.physics.params import PAPER
from dea_gym.plant import get_profile, load_twin_values, profile_model, run_open_loop, twin_config
from dea_gym.plant.profile_file import MAX_PROFILE_BYTES, profile_document
from dea_gym.sysid import Record, load_record, save_record

ROOT = Path(__file__).resolve().parents[1]
HIDDEN_RIG = """
name = "hidden"
control_period_ms = 1.0

[geometry]
L1_mm = 8.0
L2_mm = 30.0
H_mm = 1.0
prestretch1 = 3.0
prestretch2 = 3.0

[membrane]
eps_F_per_m = 4.0e-11

[amplifier]
gain_V_per_V = 2000.0
v_max_kV = 8.0
bandwidth_Hz = 3000.0

[dac]
bits = 14
span_V = 5.0

[sensor]
resolution_um = 0.1
latency_periods = [1, 3]
"""
"""A rig nobody here built by hand: another geometry, membrane, amplifier, DAC and sensor."""
HIDDEN = {
    "mu": 300e3,
    "M": 10e-3,
    "c": 0.35,
    "visco_mu": (20e3, 15e3, 25e3),
    "visco_tau": (0.02, 1.2, 12.0),
    "sensor_noise": 1.0e-6,
    "sensor_offset": 0.0,
    "sensor_latency": 2,
}
"""Its hidden truth: a softer membrane (75 Hz, zeta 0.04), branches of its own, 1 um of noise, 2 ms late."""


def _rig_file(tmp_path: Path, text: str = HIDDEN_RIG, name: str = "rig.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def _ideal_profile(tmp_path: Path) -> Path:
    """A profile file of Eq. (1) on the hidden rig's geometry, without any effect (no branches,
    noise, latency, DAC or amplifier dynamics): its identified model is its truth."""
    rig = read_rig(_rig_file(tmp_path))
    values = {"mu": 300e3, "M": 10e-3, "c": 0.35, "visco_mu": (), "visco_tau": ()}
    values |= {"sensor_noise": 0.0, "sensor_offset": 0.0, "sensor_latency": 0}
    hardware = dict(rig.hardware, amp_bandwidth=math.inf, dac_bits=None, dac_span=None, sensor_resolution=0.0)
    model = rig.membrane.replace(mu=300e3, M=10e-3, c=0.35)
    path = tmp_path / "ideal.json"
    path.write_text(json.dumps(profile_document("ideal", rig.membrane, hardware, values, model, {}, {})))
    return path


# -- the rig file ------------------------------------------------------------------------------


def test_the_example_rig_is_the_papers_rig_and_reads_as_toml_and_json(tmp_path):
    toml = read_rig(_rig_file(tmp_path, EXAMPLE))
    assert toml.membrane == PAPER and toml.latencies == (1, 2, 3, 4) and toml.control_period == 1e-3
    assert toml.hardware["amp_slew_rate"] == 1e8 and toml.hardware["sensor_resolution"] == pytest.approx(6.104e-8)
    as_json = read_rig(_rig_file(tmp_path, json.dumps(tomllib.loads(EXAMPLE)), "rig.json"))
    assert as_json.membrane == toml.membrane and as_json.hardware == toml.hardware


@pytest.mark.parametrize(
    "change, message",
    [
        (("H_mm = 1.0", "H_mm = -1.0"), r"\[geometry\] H_mm must lie in \(0.001, 100\]; got -1.0"),
        (("prestretch1 = 3.0", "prestretch1 = 0.5"), r"\[geometry\] prestretch1 must lie in \(1, 10\]"),
        (("v_max_kV = 8.0", 'v_max_kV = "8"'), r"\[amplifier\] v_max_kV must be a number in \(0, 100\]"),
        (("L2_mm = 30.0\n", ""), r"\[geometry\] L2_mm is missing: a number in \(0.1, 1000\]"),
        (("bits = 14", "bits = 14.5"), r"\[dac\] bits must be a whole number in \[1, 32\]"),
        (("latency_periods = [1, 3]", "latency_periods = [3, 1]"), r"latency_periods must lie in \[0, 100\]"),
        (("L1_mm", "L1_cm"), r"\[geometry\] unknown key\(s\) \['L1_cm'\]; allowed keys"),
        (("[sensor]", "[sensor"), "not a TOML rig file"),
    ],
)
def test_a_bad_rig_file_is_refused_naming_the_file_the_key_and_the_range(tmp_path, change, message):
    path = _rig_file(tmp_path, HIDDEN_RIG.replace(*change))
    with pytest.raises(ValueError, match=message) as err:
        read_rig(path)
    assert str(err.value).startswith(str(path))


# -- the record files --------------------------------------------------------------------------


def test_a_record_file_holds_its_units_in_the_header_and_reads_back_in_si(tmp_path):
    t = (np.arange(5) + 1) * 1e-3
    record = Record(t, np.linspace(0, 2e3, 5), np.linspace(0, 50e-6, 5))
    path = save_record(tmp_path / "step.csv", record)
    assert path.read_text().splitlines()[0] == "time [s],voltage [kV],displacement [um]"
    back = load_record(path)
    np.testing.assert_allclose(back.voltage, record.voltage, rtol=1e-9)
    np.testing.assert_allclose(back.x, record.x, rtol=1e-8)
    (tmp_path / "other.csv").write_text("displacement [mm], time [ms],voltage [V]\n0,1,0\n0.01,2,10\n0.02,3,20\n")
    other = load_record(tmp_path / "other.csv")
    np.testing.assert_allclose(other.t, [1e-3, 2e-3, 3e-3])
    np.testing.assert_allclose(other.x, [0, 10e-6, 20e-6])
    (tmp_path / "bad.csv").write_text("time [s],voltage [mV],displacement [um]\n0,0,0\n")
    with pytest.raises(
        ValueError, match=r"bad.csv: column 'voltage': unit \[mV\] unknown; allowed units \['V', 'kV'\]"
    ):
        load_record(tmp_path / "bad.csv")


def _records(tmp_path: Path, rig_text: str = HIDDEN_RIG) -> Path:
    """A folder of short, well-formed records of the hidden rig (not for fitting)."""
    folder = tmp_path / "records"
    t = (np.arange(2000) + 1) * 1e-3
    volts = np.full(2000, 1e3)
    for name, dt in (("ramp-a", 20e-3), ("chirp", 1e-3), ("step", 1e-3)):
        save_record(folder / f"{name}.csv", Record((np.arange(50) + 1) * dt, volts[:50], np.full(50, 1e-5)))
    save_record(folder / "track-sine-5hz.csv", Record(t, volts, np.zeros(2000)))
    return folder


@pytest.mark.parametrize(
    "name, record, message",
    [
        (
            "chirp.csv",
            Record((np.arange(50) + 1) * 2e-3, np.zeros(50), np.zeros(50)),
            r"chirp.csv: column 'time': samples every 2 ms; a chirp record must be sampled at the control period, 1 ms",
        ),
        (
            "step.csv",
            Record((np.arange(50) + 1) * 1e-3, np.full(50, 9e3), np.zeros(50)),
            r"step.csv: column 'voltage': 9 kV at data row 1; the commanded voltage must lie in \[0, 8\] kV",
        ),
        (
            "ramp-a.csv",
            Record((np.arange(50) + 1) * 1.5e-3, np.zeros(50), np.zeros(50)),
            r"ramp-a.csv: column 'time': samples every 1.5 ms; a ramp record must be sampled every whole multiple",
        ),
        (
            "track-sine-5hz.csv",
            Record((np.arange(50) + 1) * 1e-3, np.zeros(50), np.zeros(50)),
            r"track-sine-5hz.csv: column 'time': ends at 0.05 s; .* its whole duration, 2 s",
        ),
        (
            "track-jump.csv",
            Record((np.arange(50) + 1) * 1e-3, np.zeros(50), np.zeros(50)),
            r"track-jump.csv: a tracking record is named track-<task>.csv with a task of",
        ),
    ],
)
def test_a_bad_record_is_refused_naming_the_file_the_column_and_the_range(tmp_path, name, record, message):
    rig = read_rig(_rig_file(tmp_path))
    folder = _records(tmp_path)
    save_record(folder / name, record)
    with pytest.raises(ValueError, match=message):
        read_records(folder, rig)


def test_a_folder_without_a_chirp_is_refused(tmp_path):
    folder = _records(tmp_path)
    (folder / "chirp.csv").unlink()
    with pytest.raises(ValueError, match=r"records: needs exactly one chirp record"):
        read_records(folder, read_rig(_rig_file(tmp_path)))


def test_the_template_writes_the_papers_signals_and_the_example_rig(tmp_path, capsys):
    assert cli.main(["calibrate", "--template", str(tmp_path / "t")]) == 0
    assert (tmp_path / "t" / "rig.toml").read_text() == EXAMPLE
    names = sorted(p.stem for p in (tmp_path / "t" / "signals").glob("*.csv"))
    assert names == sorted(TEMPLATE_SIGNALS) == ["chirp", "ramp-100", "ramp-20", "step"]
    chirp = load_record(tmp_path / "t" / "signals" / "chirp.csv")
    assert len(chirp.t) == 10_000 and chirp.voltage.max() == pytest.approx(2e3, rel=1e-4)
    ramp = load_record(tmp_path / "t" / "signals" / "ramp-20.csv")
    assert ramp.t[1] - ramp.t[0] == pytest.approx(0.02) and ramp.voltage.max() == pytest.approx(4e3, rel=1e-3)
    assert cli.main(["calibrate", "--template", str(tmp_path / "t")]) == 2  # an edited rig file is not overwritten
    assert "rig.toml exists" in capsys.readouterr().err


def test_calibrate_without_its_inputs_is_one_line_and_exit_2(tmp_path, capsys):
    assert cli.main(["calibrate", "--rig", "r.toml"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "give --records, --out" in err


# -- a profile file is a plant everywhere a profile name is -----------------------------------


def test_a_profile_file_is_a_plant_of_gym_make(tmp_path):
    path = str(_ideal_profile(tmp_path))
    config = get_profile(path)
    assert config.membrane.L2 == 30e-3 and config.membrane.H == 1e-3 and config.dac is None
    env = gym.make("DEAActuator-v0", plant=path, task="sine-5hz", randomize=False)
    env.reset(seed=0)
    assert env.unwrapped.plant.config == config
    assert profile_model(path) == config.membrane.replace(visco_mu=(), visco_tau=())
    assert profile_model("twin") == PAPER


@pytest.mark.slow  # the vector env's kernels compile on a cold cache (some 7 s)
def test_a_profile_file_is_a_plant_of_the_vector_env(tmp_path):
    path = str(_ideal_profile(tmp_path))
    vector = gym.make_vec(
        "DEAActuator-v0", num_envs=3, vectorization_mode="vector_entry_point", plant=path, randomize=False
    )
    vector.reset(seed=0)
    vector.step(np.zeros((3, 1), dtype=np.float32))
    assert vector.unwrapped.plant.config.membrane.L2 == 30e-3  # the rig's geometry in every sub-env
    vector.close()


def test_the_feedforward_uses_eq_2_on_the_rigs_geometry(tmp_path):
    """On Eq. (1) itself a correct Eq. (2) tracks almost exactly (the zero-order hold's half sample
    alone: ~0.56 um at 5 Hz on a 100 um sine, DESIGN.md); with the paper's geometry it would not."""
    path = str(_ideal_profile(tmp_path))
    own = run_episode(Feedforward(), "sine-5hz", plant=path).metrics["e_rms"]
    papers = run_episode(Feedforward(), "sine-5hz", plant=get_profile(path)).metrics["e_rms"]
    assert own < 0.7 and papers > 10 * own


def test_evaluate_takes_a_profile_file(tmp_path, capsys):
    path = str(_ideal_profile(tmp_path))
    assert cli.main(["evaluate", "--task", "sine-5hz", "--plant", path, "--json", str(tmp_path / "e.json")]) == 0
    assert f"agent feedforward on plant {path}" in capsys.readouterr().out
    assert json.loads((tmp_path / "e.json").read_text())["sine-5hz"]["e_rms"] < 0.7


@pytest.mark.slow
def test_oracle_and_reproduce_take_a_profile_file(tmp_path, capsys):
    path = str(_ideal_profile(tmp_path))
    store = tmp_path / "optimum.json"
    assert cli.main(["oracle", "--plant", path, "--tasks", "sine-5hz", "--plants", "0", "--store", str(store)]) == 0
    assert path in capsys.readouterr().out and store.exists()
    assert cli.main(["reproduce", "--plant", path, "--out", str(tmp_path / "rep")]) == 0
    table = (tmp_path / "rep" / "reproduction.md").read_text()
    assert f"`{path}` plant" in table
    # the identification on Eq. (1) itself, with the rig's geometry: the rig's own mu comes back
    mu = re.search(r"mu from quasi-static ramps *\| *[\w ]+? *\| *562.01 kPa *\| *([\d.]+) kPa", table)[1]
    assert float(mu) == pytest.approx(300.0, rel=1e-3)


@pytest.mark.parametrize(
    "text, message",
    [
        ("[" * 100_000, "not a JSON profile file"),
        ('{"dea_gym_profile": 2}', "not a dea-gym profile file"),
        ("", "not a JSON profile file"),
    ],
)
def test_a_strangers_profile_file_is_refused_naming_the_file(tmp_path, capsys, text, message):
    path = tmp_path / "stranger.json"
    path.write_text(text)
    with pytest.raises(ValueError, match=message):
        get_profile(str(path))
    assert cli.main(["evaluate", "--task", "sine-5hz", "--plant", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and str(path) in err


def test_a_profile_file_chooses_no_size_and_no_code(tmp_path):
    good = json.loads(_ideal_profile(tmp_path).read_text())
    cases = {
        "branches": (("values", "visco_mu"), [1.0] * 9, r"values.visco_mu must be a list of at most 8 numbers"),
        "latency": (("values", "sensor_latency"), 10**9, r"values.sensor_latency must be a whole number in \[0, 100\]"),
        "bool": (("values", "M"), True, r"values.M must be a number"),
        "negative": (("values", "c"), -1.0, r"MembraneParams.c must lie in \(0, inf\)"),
        "dac": (("rig", "hardware", "dac_bits"), "os.system", r"rig.hardware.dac_bits must be a number"),
    }
    for name, (keys, value, message) in cases.items():
        data = json.loads(json.dumps(good))
        inner = data
        for key in keys[:-1]:
            inner = inner[key]
        inner[keys[-1]] = value
        path = tmp_path / f"{name}.json"
        path.write_text(json.dumps(data))
        with pytest.raises(ValueError, match=message) as err:
            get_profile(str(path))
        assert str(err.value).startswith(str(path)), name
    big = tmp_path / "big.json"
    big.write_bytes(b" " * (MAX_PROFILE_BYTES + 1))
    with pytest.raises(ValueError, match=r"big.json: \d+ bytes, more than a profile file may have"):
        get_profile(str(big))


def _leaves(data, path=()):
    """The paths of every value the profile's parser reads (provenance and report it does not)."""
    if isinstance(data, dict):
        for k, v in data.items():
            if k not in ("provenance", "report"):
                yield from _leaves(v, (*path, k))
    yield path


JSON = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=12),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner, max_size=4),
    max_leaves=10,
)
"""Any JSON value (``floats`` includes NaN and the infinities, which ``json`` writes)."""


@settings(max_examples=200)
@given(data=st.data())
def test_any_value_anywhere_in_a_profile_file_is_a_plant_or_a_clear_error(tmp_path_factory, data):
    folder = tmp_path_factory.mktemp("fuzz")
    document = json.loads(_ideal_profile(folder).read_text())
    keys = data.draw(st.sampled_from(sorted(_leaves(document))))
    value = data.draw(JSON)
    if keys:
        inner = document
        for key in keys[:-1]:
            inner = inner[key]
        inner[keys[-1]] = value
    else:
        document = value
    path = folder / "fuzzed.json"
    path.write_text(json.dumps(document))
    try:
        config = get_profile(str(path))
    except ValueError as e:
        assert str(e).startswith(str(path))
        return
    assert config.membrane.H > 0 and np.isfinite(config.membrane.mu)


@pytest.mark.parametrize(
    "option, name, text",
    [
        ("--rig", "rig.toml", "x" * 70_000),
        ("--rig", "rig.toml", "name = 1"),
        ("--records", "ramp-a.csv", "time [s],voltage [kV],displacement [um]\n\x00\x01"),
    ],
)
def test_a_strangers_rig_or_record_file_is_exit_2_and_one_line_naming_it(tmp_path, capsys, option, name, text):
    rig = _rig_file(tmp_path)
    folder = _records(tmp_path)
    path = (tmp_path if option == "--rig" else folder) / name
    path.write_text(text)
    args = ["calibrate", "--rig", str(path if option == "--rig" else rig), "--records", str(folder)]
    assert cli.main([*args, "--out", str(tmp_path / "out.json")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and str(path) in err
    assert not (tmp_path / "out.json").exists()


def test_the_benchmark_grid_takes_a_profile_file(tmp_path):
    path = str(_ideal_profile(tmp_path))
    spec = BenchmarkSpec(agents="feedforward", tasks="sine-5hz", plants=0, profiles=f"twin,{path}")
    assert spec.profiles == ("twin", path)
    assert all("/" not in cell.key for cell in spec.cells())
    with pytest.raises(ValueError, match=r"must be 'all' or a comma list of .* or paths of profile files \(.json\)"):
        BenchmarkSpec(agents="feedforward", tasks="sine-5hz", plants=0, profiles="my-rig.toml")


# -- the fit -----------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def hidden(tmp_path_factory):
    """The hidden plant's records (the template's signals and three tracking runs under a lab's
    rough feedforward, through the record writer), and the calibration of its rig file on them."""
    tmp = tmp_path_factory.mktemp("hidden")
    rig = read_rig(_rig_file(tmp))
    write_template(tmp / "template")
    truth = twin_config(HIDDEN, rig.hardware, rig.membrane)
    guess = rig.membrane.replace(mu=280e3, M=11e-3, c=0.4)
    tasks = ("triangle-1", "sine-5hz", "stair")
    record_simulated_rig(truth, tmp / "template" / "signals", tmp / "records", rig.control_period, tasks, guess, 7)
    records = read_records(tmp / "records", rig)
    return rig, records, calibrate(rig, records)


TOLERANCE_SE = 4.0
"""How far a fitted value may lie from the truth, in standard errors from the sensor's noise (a
Gaussian estimate beyond 4 of them has a probability of 6e-5): the twin is the hidden plant's own
model family, so the noise is the only error (the seeds are fixed; the test is deterministic)."""


@pytest.mark.slow
def test_the_fit_recovers_the_hidden_plant_within_its_noise(hidden):
    rig, records, cal = hidden
    assert cal.values["sensor_latency"] == HIDDEN["sensor_latency"]
    assert cal.search.best.status in (1, 2, 3, 4)  # converged by one of least_squares' tests
    for name in ("mu", "M", "c"):
        se = cal.standard_errors[name]
        assert se < {"mu": 0.005, "M": 0.01, "c": 0.02}[name]  # the records do pin it down
        assert abs(math.log(cal.values[name] / HIDDEN[name])) < TOLERANCE_SE * se, name
    # the noise estimate: the rms of ~50 000 residuals, a relative standard error of ~0.3 %
    assert cal.values["sensor_noise"] == pytest.approx(HIDDEN["sensor_noise"], rel=0.02)
    assert cal.model.L2 == 30e-3 and cal.model.prestretch1 == 3.0  # the rig's geometry


@pytest.mark.slow
def test_the_twin_predicts_the_held_out_tracking_error_within_15_percent(hidden):
    rig, records, cal = hidden
    assert cal.held_out == ("track-triangle-1",)  # the last tracking record by name
    held = next(r for r in records if r.name == "track-triangle-1")
    truth = twin_config(HIDDEN, rig.hardware, rig.membrane)
    hidden_e_rms = [
        np.sqrt(np.mean((run_open_loop(truth, held.record.voltage, 1e-3, seed).x_meas - held.reference()) ** 2))
        for seed in range(3)
    ]
    predicted = np.sqrt(np.mean((cal.predicted[held.name] - held.reference()) ** 2))
    assert predicted == pytest.approx(np.mean(hidden_e_rms), rel=0.15)


# -- the docs' worked example, on records made on the paper's twin ---------------------------------


@pytest.fixture(scope="module")
def worked_example(tmp_path_factory):
    """The four commands of docs/calibration.md run as written in a fresh folder, the page's
    Python block recording the template's signals on ``twin`` (the paper's rig as "your rig")."""
    page = (ROOT / "docs" / "calibration.md").read_text()
    commands = [line for line in re.search(r"```bash\n(.*?)```", page, re.S)[1].splitlines() if line.startswith("dea")]
    record = textwrap.dedent(re.search(r"```python\n(.*?)```", page, re.S)[1])
    folder = tmp_path_factory.mktemp("example")
    here = os.getcwd()
    os.chdir(folder)
    try:
        statuses = [cli.main(shlex.split(commands[0])[1:])]
        exec(compile(record, "calibration.md", "exec"), {})
        statuses += [cli.main(shlex.split(line)[1:]) for line in commands[1:]]
    finally:
        os.chdir(here)
    return folder, commands, statuses


@pytest.mark.slow
def test_the_docs_worked_example_runs_from_records_to_a_leaderboard(worked_example):
    folder, commands, statuses = worked_example
    assert len(commands) == 3 and statuses == [0, 0, 0]  # the fourth is the lab's: recording
    profile = json.loads((folder / "my-rig.json").read_text())
    assert profile["provenance"]["held_out"] == ["track-triangle-1"]
    records = profile["provenance"]["records"]
    assert set(records) == {"chirp", "ramp-100", "ramp-20", "step", "track-sine-5hz", "track-triangle-1"}
    digest = hashlib.sha256((folder / "my-rig" / "records" / "step.csv").read_bytes()).hexdigest()
    assert records["step"]["sha256"] == digest
    report = (folder / "my-rig-report" / "report.md").read_text()
    assert all(
        f"![{name}]({name}.png)" in report and (folder / "my-rig-report" / f"{name}.png").exists() for name in records
    )
    board = (folder / "my-rig-board" / "leaderboard.md").read_text()
    assert "my-rig.json" in board and "feedforward" in board and "pid" in board


@pytest.mark.slow
def test_the_papers_identification_records_on_twin_give_back_the_twin(worked_example):
    folder = worked_example[0]
    profile = json.loads((folder / "my-rig.json").read_text())
    twin, fitted = load_twin_values("twin"), profile["values"]
    errors = profile["provenance"]["standard_errors_relative"]
    assert fitted["sensor_latency"] == twin["sensor_latency"]
    for name in ("mu", "M", "c"):
        assert abs(math.log(fitted[name] / twin[name])) < TOLERANCE_SE * errors[name], name
    assert fitted["sensor_noise"] == pytest.approx(twin["sensor_noise"], rel=0.02)
    # the feedforward is told the rig's identified model: the paper's procedure on twin's records
    assert profile["model"]["mu"] == pytest.approx(PAPER.mu, rel=0.03)
