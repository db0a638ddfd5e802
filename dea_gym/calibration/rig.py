"""The rig file: what a lab knows of its actuator before calibrating a twin of it.

A small TOML file (read with the standard library's ``tomllib``) or a JSON file of the same tables.
Each key names its unit, the units a lab reads off its drawings and data sheets; :class:`Rig`
holds the values in SI units. :data:`EXAMPLE` is the paper's rig (what ``dea-gym calibrate
--template`` writes), every key explained::

    name = "my-rig"                  # the profile's name
    control_period_ms = 1.0          # the DAQ loop's period: one voltage per period

    [geometry]                       # the pure-shear actuator of Gu et al. (APL 2015), Fig. 1
    L1_mm = 10.0                     # reference length of Part A (= Part B)
    L2_mm = 50.0                     # reference width
    H_mm = 0.47                      # reference thickness
    prestretch1 = 2.0                # along the actuation direction
    prestretch2 = 2.0                # across it

    [membrane]
    eps_F_per_m = 2.39e-11           # permittivity

    [amplifier]
    gain_V_per_V = 1000.0
    v_max_kV = 10.0                  # output limit (the output cannot go below 0 V)
    bandwidth_Hz = 7500.0            # optional (default: instantaneous)
    slew_rate_V_per_us = 100.0       # optional (default: unlimited)

    [dac]                            # optional (default: an ideal analog output)
    bits = 16
    span_V = 10.0                    # over -span..+span

    [sensor]
    resolution_um = 0.06104          # one step of the reading (0: not rounded)
    latency_periods = [1, 4]         # whole control periods: searched over this range (or one number)

    [limits]                         # optional
    breakdown_field_MV_per_m = 90.0  # default: never breaks down

The mass, damping, modulus, branches and sensor noise are what the calibration fits.
"""

from __future__ import annotations

import hashlib
import json
import math
import re
import textwrap
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import tomllib

from dea_gym.hardware import DAC, Amplifier, Sensor
from dea_gym.inputs import read_bounded
from dea_gym.physics.params import PAPER, MembraneParams, check_range

MAX_RIG_BYTES = 64 * 2**10
"""The largest rig file read, bytes (the example is under 2 kB)."""
NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]{0,63}$")
"""A rig's name: what the profile is called (letters, digits, ``.``, ``_``, ``-``; at most 64)."""


@dataclass(frozen=True)
class Key:
    """One value of the rig file: its key, the size of its unit in SI units, its allowed range and
    its default (``None``: required)."""

    name: str
    scale: float
    low: float
    high: float
    default: float | None = None
    low_inclusive: bool = False
    allow_inf: bool = False

    @property
    def range(self) -> str:
        return f"{'[' if self.low_inclusive else '('}{self.low:g}, {self.high:g}]"


SECTIONS: dict[str, tuple[Key, ...]] = {
    "": (Key("control_period_ms", 1e-3, 0.01, 100.0),),
    "geometry": (
        Key("L1_mm", 1e-3, 0.1, 1000.0),
        Key("L2_mm", 1e-3, 0.1, 1000.0),
        Key("H_mm", 1e-3, 1e-3, 100.0),
        Key("prestretch1", 1.0, 1.0, 10.0),
        Key("prestretch2", 1.0, 1.0, 10.0),
    ),
    "membrane": (Key("eps_F_per_m", 1.0, 1e-13, 1e-8),),
    "amplifier": (
        Key("gain_V_per_V", 1.0, 1e-3, 1e6, low_inclusive=True),
        Key("v_max_kV", 1e3, 0.0, 100.0),
        Key("bandwidth_Hz", 1.0, 0.0, math.inf, default=math.inf, allow_inf=True),
        Key("slew_rate_V_per_us", 1e6, 0.0, math.inf, default=math.inf, allow_inf=True),
    ),
    "dac": (Key("bits", 1.0, 1.0, 32.0, low_inclusive=True), Key("span_V", 1.0, 1e-3, 1e3, low_inclusive=True)),
    "sensor": (Key("resolution_um", 1e-6, 0.0, 1000.0, low_inclusive=True),),
    "limits": (Key("breakdown_field_MV_per_m", 1e6, 0.0, 1e4, default=math.inf, allow_inf=True),),
}
"""The rig file's tables and their keys (``""``: the top level, beside ``name``); ``dac`` and
``limits`` may be left out (an ideal DAC; no breakdown)."""
MAX_LATENCY = 100
"""The largest sensor latency, control periods (:class:`dea_gym.hardware.Sensor`'s)."""


@dataclass(frozen=True)
class Rig:
    """A lab's rig, SI units (read from a rig file by :func:`read_rig`)."""

    name: str
    control_period: float
    """s."""
    membrane: MembraneParams
    """The geometry and permittivity (mu, M, c are the paper's until calibrated)."""
    hardware: dict[str, Any]
    """The amplifier, DAC, sensor resolution and breakdown field, keyed as
    :func:`dea_gym.plant.twin_config` takes them."""
    latencies: tuple[int, ...]
    """The sensor latencies the calibration searches, control periods."""
    source: str = ""
    """The file it was read from."""
    sha256: str = ""
    """The sha256 of that file's bytes."""


def _number(path: Path, where: str, key: Key, value: Any) -> float:
    """``value`` of rig-file key ``where`` checked against ``key``, in SI units."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"{path}: {where} must be a number in {key.range}; got {value!r:.40}")
    check_range(f"{path}: {where}", value, key.low, key.high, low_inclusive=key.low_inclusive, allow_inf=key.allow_inf)
    return float(value) * key.scale


def _table(path: Path, data: dict[str, Any], section: str) -> dict[str, float]:
    """The values of table ``section`` of the rig file (SI units, by key)."""
    table = data if section == "" else data.get(section, {})
    where = f"[{section}] " if section else ""
    if not isinstance(table, dict):
        raise ValueError(f"{path}: [{section}] must be a table of {[k.name for k in SECTIONS[section]]}")
    keys = {k.name: k for k in SECTIONS[section]}
    allowed = set(keys) | {"": {"name", *SECTIONS} - {""}, "sensor": {"latency_periods"}}.get(section, set())
    unknown = sorted(set(table) - allowed)
    if unknown:
        raise ValueError(f"{path}: {where}unknown key(s) {unknown}; allowed keys {sorted(allowed)}")
    values = {}
    for name, key in keys.items():
        if name not in table:
            if key.default is None:
                raise ValueError(f"{path}: {where}{name} is missing: a number in {key.range}")
            values[name] = key.default
        else:
            values[name] = _number(path, f"{where}{name}", key, table[name])
    return values


def _latencies(path: Path, value: Any) -> tuple[int, ...]:
    """The latency range of ``[sensor] latency_periods``: one whole number or ``[low, high]``."""
    pair = [value, value] if not isinstance(value, list) else value
    if len(pair) != 2 or any(isinstance(v, bool) or not isinstance(v, int) for v in pair):
        raise ValueError(
            f"{path}: [sensor] latency_periods must be a whole number or a pair [low, high] of them; got {value!r:.40}"
        )
    low, high = pair
    if not 0 <= low <= high <= MAX_LATENCY:
        raise ValueError(
            f"{path}: [sensor] latency_periods must lie in [0, {MAX_LATENCY}] with low <= high; got {value!r}"
        )
    return tuple(range(low, high + 1))


def parse_rig(data: Any, path: Path, sha256: str = "") -> Rig:
    """The :class:`Rig` of a rig file's parsed tables ``data`` (read from ``path``)."""
    if not isinstance(data, dict):
        raise ValueError(f"{path}: a rig file is a table of keys; see dea_gym.calibration.rig")
    name = data.get("name")
    if not isinstance(name, str) or not NAME.match(name):
        raise ValueError(f"{path}: name must be 1-64 letters, digits, '.', '_' or '-' (a letter or digit first)")
    top = _table(path, data, "")
    geometry = _table(path, data, "geometry")
    membrane = PAPER.replace(
        L1=geometry["L1_mm"],
        L2=geometry["L2_mm"],
        H=geometry["H_mm"],
        prestretch1=geometry["prestretch1"],
        prestretch2=geometry["prestretch2"],
        eps=_table(path, data, "membrane")["eps_F_per_m"],
    )
    amplifier = _table(path, data, "amplifier")
    dac = _table(path, data, "dac") if "dac" in data else None
    if dac is not None and dac["bits"] != int(dac["bits"]):
        raise ValueError(f"{path}: [dac] bits must be a whole number in [1, 32]; got {dac['bits']!r}")
    sensor = data.get("sensor")
    if not isinstance(sensor, dict) or "latency_periods" not in sensor:
        raise ValueError(f"{path}: [sensor] latency_periods is missing: a whole number or a pair [low, high]")
    hardware = {
        "amp_gain": amplifier["gain_V_per_V"],
        "amp_v_max": amplifier["v_max_kV"],
        "amp_bandwidth": amplifier["bandwidth_Hz"],
        "amp_slew_rate": amplifier["slew_rate_V_per_us"],
        "dac_bits": None if dac is None else int(dac["bits"]),
        "dac_span": None if dac is None else dac["span_V"],
        "sensor_resolution": _table(path, data, "sensor")["resolution_um"],
        "breakdown_field": _table(path, data, "limits")["breakdown_field_MV_per_m"],
    }
    Amplifier(hardware["amp_gain"], hardware["amp_v_max"], hardware["amp_bandwidth"], hardware["amp_slew_rate"])
    Sensor(resolution=hardware["sensor_resolution"])
    if dac is not None:
        DAC(hardware["dac_bits"], hardware["dac_span"])
    return Rig(
        name=name,
        control_period=top["control_period_ms"],
        membrane=membrane,
        hardware=hardware,
        latencies=_latencies(path, sensor["latency_periods"]),
        source=str(path),
        sha256=sha256,
    )


def read_rig(path: str | Path) -> Rig:
    """The rig of the rig file at ``path`` (``.toml``, or ``.json`` of the same tables); a
    ``ValueError`` naming the file, the key and its allowed range for anything else."""
    path = Path(path)
    raw = read_bounded(path, MAX_RIG_BYTES, "rig file")
    try:
        text = raw.decode()
        data = json.loads(text) if path.suffix == ".json" else tomllib.loads(text)
    except (UnicodeDecodeError, ValueError) as e:  # tomllib.TOMLDecodeError and JSONDecodeError are ValueErrors
        kind = "JSON" if path.suffix == ".json" else "TOML"
        raise ValueError(f"{path}: not a {kind} rig file ({e})") from None
    return parse_rig(data, path, hashlib.sha256(raw).hexdigest())


EXAMPLE = textwrap.dedent(__doc__.split("::\n\n", 1)[1].split("\n\nThe mass", 1)[0]) + "\n"
"""The paper's rig as a rig file (the module docstring's example): what ``--template`` writes."""
