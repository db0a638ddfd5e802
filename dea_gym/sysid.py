"""System identification: the paper's procedure, as a library, for simulated or measured data.

1. ``fit_shear_modulus``: mu from quasi-static voltage ramps, by least squares on the static
   curve of Eq. (1) (Fig. 2(b)); the geometry and permittivity are given.
2. ``fit_mass_damping``: M from the chirp's resonance frequency and c from the chirp's transfer
   function at resonance, given mu (Fig. 2(c)).

Records are :class:`Record` (time s, voltage V, displacement m), from an experiment in this package
or from a user's CSV via :func:`load_record` (and written by :func:`save_record`).

The record file: a CSV whose header names the columns ``time``, ``voltage`` (the voltage commanded of
the amplifier's output) and ``displacement`` (what the sensor measured), in any order, each with its
unit in brackets: ``time [s]`` or ``[ms]``, ``voltage [V]`` or ``[kV]``, ``displacement [m]``,
``[mm]``, ``[um]`` or ``[µm]``. A name without a unit is in SI units. Other columns are ignored.
"""

from __future__ import annotations

import csv
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from dea_gym.csvfile import read_columns
from dea_gym.inputs import checked_size
from dea_gym.physics import model
from dea_gym.physics.params import MembraneParams
from dea_gym.plant import PlantConfig, run_open_loop

MAX_DISPLACEMENT = 5e-3
"""Largest displacement a record may hold, m: a file in µm or mm fails this check."""
MAX_VOLTAGE = 20e3
"""Largest voltage a record may hold, V: a file in mV fails this check."""


@dataclass(frozen=True)
class Record:
    """A uniformly sampled experiment: times (s), the applied voltage (V) and the measured
    displacement (m). ``x`` may have a trailing batch axis."""

    t: np.ndarray
    voltage: np.ndarray
    x: np.ndarray
    source: str = field(default="record", compare=False)

    def __post_init__(self) -> None:
        t, v, x = (np.asarray(a, dtype=float) for a in (self.t, self.voltage, self.x))
        where = f"{self.source}: "
        if t.ndim != 1 or len(t) < 3 or v.shape[:1] != t.shape or x.shape[:1] != t.shape:
            raise ValueError(f"{where}time, voltage and displacement must be columns of one length >= 3")
        for name, a in (("time", t), ("voltage", v), ("displacement", x)):
            if not np.all(np.isfinite(a)):
                raise ValueError(
                    f"{where}{name} holds NaN or inf "
                    f"(first at row {int(np.argmin(np.isfinite(a).all(axis=tuple(range(1, a.ndim)))))})"
                )
        dt = np.diff(t)
        if np.any(dt <= 0):
            raise ValueError(f"{where}time must be strictly increasing (row {int(np.argmax(dt <= 0)) + 1})")
        if np.max(dt) - np.min(dt) > 1e-3 * np.mean(dt):
            raise ValueError(
                f"{where}time must be uniformly sampled (steps from {np.min(dt):g} to {np.max(dt):g} s); "
                "resample it first"
            )
        if np.max(np.abs(x)) > MAX_DISPLACEMENT:
            raise ValueError(
                f"{where}displacement must be in metres, within +-{MAX_DISPLACEMENT:g} m; "
                f"got up to {np.max(np.abs(x)):g} (µm or mm?)"
            )
        if np.max(np.abs(v)) > MAX_VOLTAGE:
            raise ValueError(
                f"{where}voltage must be in volts, within +-{MAX_VOLTAGE:g} V; got up to {np.max(np.abs(v)):g}"
            )
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "voltage", v)
        object.__setattr__(self, "x", x)


UNITS: dict[str, dict[str, float]] = {
    "time": {"s": 1.0, "ms": 1e-3},
    "voltage": {"V": 1.0, "kV": 1e3},
    "displacement": {"m": 1.0, "mm": 1e-3, "um": 1e-6, "µm": 1e-6},
}
"""The units a record file's header may give each column, unit -> its size in SI units."""
WRITTEN_UNITS = {"time": "s", "voltage": "kV", "displacement": "um"}
"""The units :func:`save_record` writes."""
MAX_RECORD_BYTES = 64 * 2**20
"""The largest record file read, bytes (some 2 million rows: half an hour at 1 kHz; reading one
takes some 200 MB while the CSV rows are parsed)."""
_HEADER_CELL = re.compile(r"^\s*([A-Za-z_]+)\s*(?:\[\s*([^\]]*?)\s*\])?\s*$")


def _header_units(path: Path) -> tuple[dict[str, str], dict[str, float]]:
    """The header cell that names each record column in the file at ``path``, and its unit's size."""
    try:
        with path.open(newline="") as f:
            header = next(csv.reader(f), [])
    except (UnicodeDecodeError, csv.Error) as e:
        raise ValueError(f"{path}: must be a text CSV file with a header row ({e})") from None
    cells, scales = {}, {}
    for cell in header:
        match = _HEADER_CELL.match(cell)
        if match is None or match[1] not in UNITS or match[1] in cells:
            continue
        name, unit = match[1], match[2]
        allowed = UNITS[name]
        if unit is not None and unit not in allowed:
            raise ValueError(f"{path}: column {name!r}: unit [{unit}] unknown; allowed units {list(allowed)}")
        cells[name], scales[name] = cell.strip(), allowed[unit] if unit is not None else 1.0
    return cells, scales


def load_record(path: str | Path) -> Record:
    """Read a record file (the module docstring's format) as a :class:`Record` in SI units. A
    file that cannot be one (see its checks), or a file larger than :data:`MAX_RECORD_BYTES`,
    raises ``ValueError`` naming the file and the column."""
    path = Path(path)
    checked_size(path, MAX_RECORD_BYTES, "record file")
    cells, scales = _header_units(path)
    names = [cells.get(n, n) for n in UNITS]
    units = "time [s|ms], voltage [V|kV], displacement [m|mm|um]; no unit: SI"
    columns = read_columns(path, names, units)
    t, v, x = (columns[cell] * scales.get(n, 1.0) for n, cell in zip(UNITS, names, strict=True))
    return Record(t=t, voltage=v, x=x, source=str(path))


def save_record(path: str | Path, record: Record) -> Path:
    """Write ``record`` (one run, no batch axis) as a record file with the units of
    :data:`WRITTEN_UNITS` and nine significant digits (0.1 pm of a 100 um displacement)."""
    if record.x.ndim != 1:
        raise ValueError("save_record writes one record, not a batch")
    path = Path(path)
    header = [f"{n} [{u}]" for n, u in WRITTEN_UNITS.items()]
    table = np.column_stack(
        [a / UNITS[n][WRITTEN_UNITS[n]] for n, a in zip(UNITS, (record.t, record.voltage, record.x), strict=True)]
    )
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savetxt(path, table, fmt="%.9g", delimiter=",", header=",".join(header), comments="")
    return path


def fit_shear_modulus(records: list[Record], p: MembraneParams, min_displacement: float = 5e-6) -> np.ndarray | float:
    """mu (Pa) that best fits the static curve of Eq. (1) to quasi-static ramp records.

    At equilibrium ``G mu s(lam) + eps_factor(lam) V^2 = 0`` (``s`` the spring shape), which is
    linear in mu; the fit minimises the squared force residual over every sample whose
    displacement exceeds ``min_displacement`` (below it the sensor noise dominates the force).
    """
    num = den = 0.0
    for r in records:
        lam = model.stretch(r.x, p)
        v = r.voltage if r.x.ndim == 1 else r.voltage[:, None]
        a = p.G * model.spring_shape(lam, p)
        b = model.electrostatic_factor(lam, p) * v * v
        use = r.x > min_displacement
        num = num + np.sum(np.where(use, a * b, 0.0), axis=0)
        den = den + np.sum(np.where(use, a * a, 0.0), axis=0)
    if np.any(den == 0):
        raise ValueError(f"fit_shear_modulus: no sample above {min_displacement:g} m; is the displacement in metres?")
    mu = -num / den
    return float(mu) if np.ndim(mu) == 0 else mu


def frequency_response(t: np.ndarray, u: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Empirical transfer function ``Y(f) / U(f)`` of uniformly sampled records (axis 0 is time;
    ``y`` may carry a batch axis); returns ``(f Hz, H)``."""
    dt = float(np.mean(np.diff(t)))
    f = np.fft.rfftfreq(len(t), dt)
    u = u - np.mean(u, axis=0)
    y = y - np.mean(y, axis=0)
    U = np.fft.rfft(u, axis=0)
    return f, np.fft.rfft(y, axis=0) / (U if y.ndim == 1 else U[:, None])


RESONANCE_SMOOTHING = 2.0
"""Width of the moving average over the transfer function's magnitude before its peak is taken,
Hz: a third of the twin's half-power bandwidth (~6 Hz), it averages the ripple of the sweep and the
sensor noise (the raw peak of one noisy record moves by up to 0.8 %; the smoothed one by 0.05 %)."""


def _resonance_peak(t, voltage, x, band, smoothing: float = RESONANCE_SMOOTHING):
    f, h = frequency_response(t, np.square(voltage), x)
    inside = (f >= band[0]) & (f <= band[1])
    f, h = f[inside], np.abs(h[inside])
    width = max(1, int(round(smoothing / (f[1] - f[0]))) | 1)  # odd, in bins
    if width > 1:
        kernel = np.ones(width) / width
        h = np.apply_along_axis(lambda col: np.convolve(col, kernel, mode="same"), 0, h)
    i = np.argmax(h, axis=0)
    # a parabola through the peak bin and its neighbours refines the frequency below the bin width
    i = np.clip(i, 1, len(f) - 2)

    def take(j):
        return np.take_along_axis(h, np.atleast_1d(j)[None], 0)[0] if h.ndim == 2 else h[j]

    y0, y1, y2 = take(i - 1), take(i), take(i + 1)
    shift = 0.5 * (y0 - y2) / (y0 - 2 * y1 + y2)
    df = f[1] - f[0]
    peak = y1 - 0.25 * (y0 - y2) * shift
    return f[i] + shift * df, peak


def chirp_resonance(t: np.ndarray, voltage: np.ndarray, x: np.ndarray, band: tuple[float, float] = (5.0, 95.0)):
    """Resonance frequency (Hz) from a chirp experiment: the peak of ``|X(f) / U(f)|`` inside
    ``band`` (smoothed over :data:`RESONANCE_SMOOTHING`), where the input ``u = voltage^2`` is what
    the Maxwell stress is proportional to."""
    fn, _ = _resonance_peak(t, voltage, x, band)
    return float(fn) if np.ndim(fn) == 0 else fn


def fit_mass_damping(
    record: Record, mu: float, p: MembraneParams, band: tuple[float, float] = (5.0, 95.0), iterations: int = 4
) -> tuple[float, float]:
    """(M kg, c N s/m) from a chirp record, given mu, the paper's way (Fig. 2(c)): M places the
    resonance of Eq. (1) at the measured one, and c makes Eq. (1) reproduce the measured peak
    displacement.

    M: for Eq. (1) linearised about the record's mean stretch, ``w_n^2 = k / M`` with ``k`` the
    stiffness there (the Maxwell term's own slope included). c: started from the transfer
    function's peak (``|H| = L1 b / (c w_n)``, ``b`` the Maxwell force per V^2), then corrected
    ``iterations`` times by simulating Eq. (1) with the record's voltage (the peak scales as 1/c).
    The record must be one uniformly sampled run (no batch axis) of a voltage held per sample.
    """
    if record.x.ndim != 1:
        raise ValueError("fit_mass_damping takes one record, not a batch")
    fn, peak = _resonance_peak(record.t, record.voltage, record.x, band)
    lam = model.stretch(float(np.mean(record.x)), p)
    pm = p.replace(mu=mu)
    v2 = float(np.mean(np.square(record.voltage)))
    h = 1e-6
    maxwell_slope = (model.electrostatic_factor(lam + h, pm) - model.electrostatic_factor(lam - h, pm)) / (2 * h) * v2
    wn = 2.0 * math.pi * float(fn)
    M = float((model.linear_stiffness(pm, lam) - maxwell_slope) / wn**2)
    c = float(p.L1 * model.electrostatic_factor(lam, pm) / (wn * peak))
    dt = float(np.mean(np.diff(record.t)))
    measured_peak = float(np.max(record.x))
    for _ in range(iterations):
        simulated = run_open_loop(PlantConfig(membrane=pm.replace(M=M, c=c)), record.voltage, dt)
        c *= float(np.max(simulated.x)) / measured_peak
    return M, c
