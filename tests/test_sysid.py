"""dea_gym.sysid: the paper's identification recovers Eq. (1)'s parameters, and user files are checked."""

import numpy as np
import pytest

from dea_gym import sysid
from dea_gym.experiments import run_paper_experiments
from dea_gym.physics import PAPER
from dea_gym.plant import PROFILES


@pytest.fixture(scope="module")
def nominal_run():
    return run_paper_experiments(PROFILES["nominal"])


def test_recovers_nominal_parameters_within_one_percent(nominal_run):
    mu = sysid.fit_shear_modulus([sysid.Record(t=r.t, voltage=v, x=r.x_meas) for v, r in nominal_run.ramps], PAPER)
    assert mu == pytest.approx(PAPER.mu, rel=0.01)
    volts, chirp = nominal_run.chirp
    M, c = sysid.fit_mass_damping(sysid.Record(t=chirp.t, voltage=volts, x=chirp.x_meas), mu, PAPER)
    assert M == pytest.approx(PAPER.M, rel=0.01)
    assert c == pytest.approx(PAPER.c, rel=0.01)


def _write(path, header, rows):
    path.write_text(",".join(header) + "\n" + "\n".join(",".join(map(str, r)) for r in rows) + "\n")
    return path


def test_load_record_reads_a_csv_in_any_column_order(tmp_path):
    t = np.arange(10) * 1e-3
    path = _write(tmp_path / "ok.csv", ["displacement", "time", "voltage"], zip(t * 1e-3, t, 1000 + t, strict=True))
    record = sysid.load_record(path)
    np.testing.assert_allclose(record.t, t)
    np.testing.assert_allclose(record.x, t * 1e-3)


@pytest.mark.parametrize(
    "header, rows, message",
    [
        (["time", "voltage"], [(0, 1), (1, 2), (2, 3)], r"missing column\(s\) \['displacement'\]"),
        (["time", "voltage", "displacement"], [(0, 1, 0), (1, 2, "nan"), (2, 3, 0)], "displacement holds NaN"),
        (["time", "voltage", "displacement"], [(0, 1, 0), (2, 2, 0), (1, 3, 0)], "strictly increasing"),
        (["time", "voltage", "displacement"], [(0, 1, 0), (1, 2, 0), (3, 3, 0)], "uniformly sampled"),
        (["time", "voltage", "displacement"], [(0, 1, 0), (1, 2, 50.0), (2, 3, 110.0)], r"metres.*µm or mm"),
        (["time", "voltage", "displacement"], [(0, 1, 0), (1, "x", 0), (2, 3, 0)], "must be a number"),
    ],
)
def test_bad_user_files_get_clear_errors(tmp_path, header, rows, message):
    path = _write(tmp_path / "bad.csv", header, rows)
    with pytest.raises(ValueError, match=message):
        sysid.load_record(path)


def test_fit_needs_displacements_in_metres():
    t = np.arange(10.0)
    with pytest.raises(ValueError, match="no sample above"):
        sysid.fit_shear_modulus([sysid.Record(t=t, voltage=t, x=np.zeros(10))], PAPER)
