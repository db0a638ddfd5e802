"""A rig's records: the experiments a calibration fits, one record file each, in one folder.

A record file is :mod:`dea_gym.sysid`'s (``time [s]``, ``voltage [kV]``, ``displacement [um]``,
units in the header): row ``k`` holds the voltage commanded of the amplifier's output for control
period ``k`` and the displacement the sensor measured at its end, ``time`` = ``(k + 1)`` periods
from the start, the actuator at rest before the first row. The file's name says which experiment
it is:

- ``ramp*.csv``: quasi-static voltage ramps (the paper's Fig. 2(b); at least one); sampled at the
  control period or at any whole multiple of it up to 1 s;
- ``chirp*.csv``: the chirp (Fig. 2(c); exactly one), at the control period;
- ``step*.csv``: voltage steps (Fig. 2(d); at least one), at the control period;
- ``track-<task>.csv``: a tracking run of paper task ``<task>`` (``dea_gym.tasks.PAPER_TASKS``)
  under any controller (at least one), at the control period.

:data:`TEMPLATE_SIGNALS` are the voltage programs of the first three kinds (the paper's, from
:mod:`dea_gym.tasks.identification`), which :func:`write_template` writes beside an example rig file;
:func:`record_simulated_rig` plays them on a simulated plant, to try the workflow without a rig.
"""

from __future__ import annotations

import hashlib
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from dea_gym.calibration.rig import EXAMPLE, Rig
from dea_gym.experiments import RAMP_DT, identification_programs
from dea_gym.physics.feedforward import feedforward_voltages
from dea_gym.physics.params import PAPER, MembraneParams
from dea_gym.plant import PlantConfig, run_open_loop
from dea_gym.sysid import Record, load_record, save_record
from dea_gym.tasks import PAPER_TASKS

KINDS = ("ramp", "chirp", "step", "track")
"""The experiments, in the order a report lists them."""
MAX_RECORDS = 64
"""The most record files a folder may hold."""
MAX_FOLDER_BYTES = 256 * 2**20
"""The most bytes the record files of a folder may hold together (each at most
:data:`dea_gym.sysid.MAX_RECORD_BYTES`)."""
MAX_RAMP_PERIOD = 1.0
"""The longest sample period of a ramp record, s."""


@dataclass(frozen=True)
class RigRecord:
    """One record file, read: its experiment ``kind``, its ``name`` (the file's stem), the
    ``record`` (SI units), the sha256 of the file's bytes and, for a tracking run, its ``task``."""

    kind: str
    name: str
    record: Record
    sha256: str
    task: str | None = None

    @property
    def dt(self) -> float:
        """The sample period, s."""
        return float(self.record.t[1] - self.record.t[0])

    def reference(self) -> np.ndarray:
        """A tracking run's reference at its samples, m."""
        return PAPER_TASKS[self.task].position(self.record.t)


def record_kind(path: Path) -> tuple[str, str | None]:
    """(kind, task) of the record file at ``path``, from its name (the module docstring's list)."""
    stem = path.stem
    if stem.startswith("track-"):
        task = stem[len("track-") :]
        if task not in PAPER_TASKS:
            raise ValueError(
                f"{path}: a tracking record is named track-<task>.csv with a task of {list(PAPER_TASKS)}; got {task!r}"
            )
        return "track", task
    for kind in ("ramp", "chirp", "step"):
        if stem.startswith(kind):
            return kind, None
    raise ValueError(f"{path}: the name must start with ramp, chirp, step or track-<task> (it says the experiment)")


def check_record(path: Path, kind: str, record: Record, rig: Rig) -> None:
    """``ValueError`` naming the file, the column and the allowed range unless ``record`` is a
    ``kind`` record of ``rig`` (its sample period, its voltages within the amplifier's range)."""
    period = rig.control_period
    dt = float(np.mean(np.diff(record.t)))
    multiple = dt / period
    if kind == "ramp":
        if not (abs(multiple - round(multiple)) <= 1e-3 * multiple and period * (1 - 1e-3) <= dt <= MAX_RAMP_PERIOD):
            raise ValueError(
                f"{path}: column 'time': samples every {dt * 1e3:g} ms; a ramp record must be sampled every whole "
                f"multiple of the control period, {period * 1e3:g} ms ({rig.source}), up to {MAX_RAMP_PERIOD:g} s"
            )
    elif abs(multiple - 1.0) > 1e-3:
        raise ValueError(
            f"{path}: column 'time': samples every {dt * 1e3:g} ms; a {kind} record must be sampled at the control "
            f"period, {period * 1e3:g} ms ({rig.source})"
        )
    v_max = rig.hardware["amp_v_max"]
    outside = (record.voltage < 0.0) | (record.voltage > v_max)
    if np.any(outside):
        row = int(np.argmax(outside))
        raise ValueError(
            f"{path}: column 'voltage': {record.voltage[row] / 1e3:g} kV at data row {row + 1}; the commanded voltage "
            f"must lie in [0, {v_max / 1e3:g}] kV (the amplifier's range, {rig.source})"
        )
    if kind == "track":
        duration = PAPER_TASKS[record_kind(path)[1]].duration
        if abs(record.t[-1] - duration) > period:
            raise ValueError(
                f"{path}: column 'time': ends at {record.t[-1]:g} s; a tracking record of this task must run its "
                f"whole duration, {duration:g} s (one row per control period)"
            )


def read_records(folder: str | Path, rig: Rig) -> list[RigRecord]:
    """The record files of ``folder`` (``*.csv``, by name), read and checked against ``rig``: at
    least one ramp, exactly one chirp, at least one step and at least one tracking run."""
    folder = Path(folder)
    if not folder.is_dir():
        raise ValueError(f"{folder}: not a folder of record files")
    paths = sorted(folder.glob("*.csv"))
    if len(paths) > MAX_RECORDS:
        raise ValueError(f"{folder}: {len(paths)} CSV files, more than {MAX_RECORDS}; keep the records only")
    total = sum(p.stat().st_size for p in paths)
    if total > MAX_FOLDER_BYTES:
        raise ValueError(f"{folder}: {total} bytes of CSV files, more than {MAX_FOLDER_BYTES}; not read")
    records = []
    for path in paths:
        kind, task = record_kind(path)
        record = load_record(path)
        if record.x.ndim != 1:
            raise ValueError(f"{path}: one record per file")
        check_record(path, kind, record, rig)
        records.append(RigRecord(kind, path.stem, record, hashlib.sha256(path.read_bytes()).hexdigest(), task))
    counts = {kind: sum(r.kind == kind for r in records) for kind in KINDS}
    needed = {"ramp": "at least one", "chirp": "exactly one", "step": "at least one", "track": "at least one"}
    wrong = [k for k, n in counts.items() if n == 0 or (k == "chirp" and n != 1)]
    if wrong:
        raise ValueError(
            f"{folder}: needs {', '.join(f'{needed[k]} {k} record' for k in wrong)}; found {counts} "
            "(record files are named ramp*.csv, chirp*.csv, step*.csv, track-<task>.csv)"
        )
    return sorted(records, key=lambda r: (KINDS.index(r.kind), r.name))


def template_signals(control_period: float) -> dict[str, tuple[float, np.ndarray]]:
    """The identification signals to play on a rig, name -> (sample period s, voltages V, each
    held over its period): the paper's (:func:`dea_gym.experiments.identification_programs`), the
    1 -> 100 Hz chirp ``1 kV (1 + sin phi)`` and a 2 s step to 3857 V (110 um in the paper's model)
    at ``control_period``, and the ramps at 0.1 and 0.02 kV/s to 4 kV sampled every 20 ms (or the
    whole number of control periods nearest to it)."""
    ramp_dt = control_period * max(1, round(RAMP_DT / control_period))
    return identification_programs(control_period, ramp_dt)


TEMPLATE_SIGNALS = tuple(template_signals(1e-3))
"""The names of the template's signals (each a file ``signals/<name>.csv``)."""


def write_template(folder: str | Path, control_period: float = 1e-3) -> list[Path]:
    """Write ``rig.toml`` (the paper's rig, :data:`dea_gym.calibration.rig.EXAMPLE`; refused if
    the folder has one) and the identification signals (:func:`template_signals`) as
    ``signals/<name>.csv``: a record file's columns with the displacement left at 0, for the lab to
    fill with what its sensor measures."""
    folder = Path(folder)
    rig = folder / "rig.toml"
    if rig.exists():
        raise ValueError(f"{rig} exists (your rig file?); the template writes into a new folder")
    folder.mkdir(parents=True, exist_ok=True)
    rig.write_text(EXAMPLE)
    written = [rig]
    for name, (dt, volts) in template_signals(control_period).items():
        t = (np.arange(len(volts)) + 1) * dt
        written.append(save_record(folder / "signals" / f"{name}.csv", Record(t, volts, np.zeros_like(volts), name)))
    return written


def record_simulated_rig(
    config: PlantConfig,
    signals: str | Path,
    out: str | Path,
    control_period: float,
    tasks: Sequence[str] = (),
    model: MembraneParams = PAPER,
    seed: int = 0,
) -> list[Path]:
    """What a rig would record, for trying the workflow without one: each signal of the folder
    ``signals`` (:func:`write_template`'s) played open loop on the plant ``config`` at
    ``control_period`` (a signal sampled every ``m`` periods held for ``m`` periods and its
    reading taken at the last), and a tracking run of each of ``tasks`` under the feedforward
    Eq. (2) of ``model`` (default the paper's: give your rig's geometry); written as record files
    into ``out``, each with its own noise (seeded ``[seed, i]``)."""
    out = Path(out)
    programs = []
    for path in sorted(Path(signals).glob("*.csv")):
        signal = load_record(path)
        programs.append((path.stem, round(float(signal.t[1] - signal.t[0]) / control_period), signal.voltage))
    for task in tasks:
        trajectory = PAPER_TASKS[task]
        volts = feedforward_voltages(trajectory, control_period, trajectory.steps(control_period), model)[0]
        programs.append((f"track-{task}", 1, volts))
    written = []
    for i, (name, m, volts) in enumerate(programs):
        response = run_open_loop(config, np.repeat(volts, m), control_period, np.random.default_rng([seed, i]))
        t = (np.arange(len(volts)) + 1) * m * control_period
        written.append(save_record(out / f"{name}.csv", Record(t, volts, response.x_meas[m - 1 :: m], name)))
    return written
