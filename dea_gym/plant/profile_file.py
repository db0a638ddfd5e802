"""A profile file: a twin calibrated from a lab's records (``dea-gym calibrate``), a plant wherever a
profile name is (:func:`dea_gym.plant.get_profile` takes its path).

A JSON file; what a plant is made of is read, the rest is for people:

- ``dea_gym_profile``: the format's version, :data:`FORMAT`;
- ``name``: the rig's name;
- ``rig``: ``geometry`` (``L1``, ``L2``, ``H``, ``prestretch1``, ``prestretch2``, ``eps``; SI units)
  and ``hardware`` (the keys :func:`dea_gym.plant.twin_config` takes; ``null`` for an infinite
  bandwidth, slew rate or breakdown field, and for no DAC);
- ``values``: the twin's values (:data:`dea_gym.plant.TWIN_FIELDS`, SI units);
- ``model``: ``mu``, ``M`` and ``c`` of Eq. (1) identified the paper's way on the rig's records
  (:mod:`dea_gym.sysid`): what an agent is told of the plant, as the paper's identified parameters
  are on the paper's rig (:func:`dea_gym.plant.profile_model`);
- ``provenance`` and ``report``: how it was made, not read here.

A file from anyone is data only: it names no code, and its size, its nesting and the number of its
viscoelastic branches are bounded before anything is built from it.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from dea_gym.inputs import read_bounded
from dea_gym.physics.params import PAPER, MembraneParams
from dea_gym.plant.config import PlantConfig
from dea_gym.plant.profiles import TWIN_FIELDS, twin_config

FORMAT = 1
"""The version of the profile file's format this code reads and writes."""
SUFFIX = ".json"
"""How a profile file's name ends: a plant argument ending so is a path, not a profile name."""
MAX_PROFILE_BYTES = 4 * 2**20
"""The largest profile file read, bytes (a calibration writes some 10 kB)."""
MAX_BRANCHES = 8
"""The most viscoelastic branches a profile file may give (a calibration fits three)."""
GEOMETRY = ("L1", "L2", "H", "prestretch1", "prestretch2", "eps")
"""The rig's geometry and permittivity, keys of ``rig.geometry``."""
HARDWARE = (
    "amp_gain",
    "amp_v_max",
    "amp_bandwidth",
    "amp_slew_rate",
    "dac_bits",
    "dac_span",
    "sensor_resolution",
    "breakdown_field",
)
"""The rig's hardware, keys of ``rig.hardware`` (those of :func:`dea_gym.plant.twin_config`)."""
INFINITE_WHEN_NULL = ("amp_bandwidth", "amp_slew_rate", "breakdown_field")
"""Hardware values that ``null`` makes infinite (JSON has no infinity)."""
MODEL = ("mu", "M", "c")
"""The identified Eq. (1) values of ``model``."""


@dataclass(frozen=True)
class ProfileFile:
    """A profile file, read: its rig's ``name``, the plant ``config`` and the ``model`` an agent is
    told (Eq. (1) with the rig's geometry and the identified mu, M and c)."""

    name: str
    config: PlantConfig
    model: MembraneParams


def is_profile_file(plant: str) -> bool:
    """Whether the plant argument ``plant`` names a profile file (it ends with :data:`SUFFIX`)."""
    return plant.endswith(SUFFIX)


def hardware_json(hw: dict[str, Any]) -> dict[str, Any]:
    """``hw`` as ``rig.hardware`` holds it (infinities as ``null``)."""
    return {k: None if k in INFINITE_WHEN_NULL and hw[k] == math.inf else hw[k] for k in HARDWARE}


def profile_document(
    name: str,
    geometry: MembraneParams,
    hardware: dict[str, Any],
    values: dict[str, Any],
    model: MembraneParams,
    provenance: dict[str, Any],
    report: dict[str, Any],
) -> dict[str, Any]:
    """A profile file's contents (the module docstring's keys) for a twin of ``values`` on a rig of
    ``geometry`` (its ``GEOMETRY`` fields are read) and ``hardware``, told to agents as ``model``;
    :func:`parse_profile` reads it back to the same plant."""
    return {
        "dea_gym_profile": FORMAT,
        "name": name,
        "rig": {"geometry": {k: float(getattr(geometry, k)) for k in GEOMETRY}, "hardware": hardware_json(hardware)},
        "values": {
            k: [float(x) for x in v] if isinstance(v, tuple) else v if isinstance(v, int) else float(v)
            for k, v in values.items()
        },
        "model": {k: float(getattr(model, k)) for k in MODEL},
        "provenance": provenance,
        "report": report,
    }


def _mapping(data: Any, keys: tuple[str, ...], where: str) -> dict[str, Any]:
    if not isinstance(data, dict):
        raise ValueError(f"{where} must be an object with keys {list(keys)}")
    missing = [k for k in keys if k not in data]
    if missing:
        raise ValueError(f"{where} misses {missing}; it needs {list(keys)}")
    return {k: data[k] for k in keys}


def _real(value: Any, where: str, allow_null: bool = False) -> float | None:
    if value is None and allow_null:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float)) or abs(value) > 1e300:
        raise ValueError(f"{where} must be a number; got {value!r:.40}")
    return float(value)


def _whole(value: Any, where: str, low: int, high: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
        raise ValueError(f"{where} must be a whole number in [{low}, {high}]; got {value!r:.40}")
    return value


def _branches(value: Any, where: str) -> tuple[float, ...]:
    if not isinstance(value, list) or len(value) > MAX_BRANCHES:
        raise ValueError(f"{where} must be a list of at most {MAX_BRANCHES} numbers (one per branch)")
    return tuple(_real(v, f"{where}[{i}]") for i, v in enumerate(value))


def parse_profile(data: Any) -> ProfileFile:
    """The :class:`ProfileFile` of a profile file's parsed JSON ``data``; ``ValueError`` naming the
    field (and its allowed range) for anything that is not one."""
    if not isinstance(data, dict) or data.get("dea_gym_profile") != FORMAT:
        raise ValueError(f"not a dea-gym profile file (format {FORMAT}: a JSON object with dea_gym_profile = {FORMAT})")
    name = data.get("name")
    if not isinstance(name, str) or not 0 < len(name) <= 64:
        raise ValueError("name must be a string of 1-64 characters")
    rig = _mapping(data.get("rig"), ("geometry", "hardware"), "rig")
    geometry = {
        k: _real(v, f"rig.geometry.{k}") for k, v in _mapping(rig["geometry"], GEOMETRY, "rig.geometry").items()
    }
    hw = _mapping(rig["hardware"], HARDWARE, "rig.hardware")
    nullable = (*INFINITE_WHEN_NULL, "dac_bits", "dac_span")
    hardware = {k: _real(hw[k], f"rig.hardware.{k}", allow_null=k in nullable) for k in HARDWARE}
    if (hardware["dac_bits"] is None) != (hardware["dac_span"] is None):
        raise ValueError("rig.hardware.dac_bits and dac_span must both be null (no DAC) or both numbers")
    if hardware["dac_bits"] is not None:
        hardware["dac_bits"] = _whole(hw["dac_bits"], "rig.hardware.dac_bits", 1, 32)
    hardware |= {k: math.inf for k in INFINITE_WHEN_NULL if hardware[k] is None}
    raw = _mapping(data.get("values"), TWIN_FIELDS, "values")
    values: dict[str, Any] = {
        k: _real(raw[k], f"values.{k}") for k in TWIN_FIELDS if k not in ("visco_mu", "visco_tau", "sensor_latency")
    }
    values["visco_mu"] = _branches(raw["visco_mu"], "values.visco_mu")
    values["visco_tau"] = _branches(raw["visco_tau"], "values.visco_tau")
    values["sensor_latency"] = _whole(raw["sensor_latency"], "values.sensor_latency", 0, 100)
    model = {k: _real(v, f"model.{k}") for k, v in _mapping(data.get("model"), MODEL, "model").items()}
    base = PAPER.replace(**geometry)
    return ProfileFile(name=name, config=twin_config(values, hardware, base), model=base.replace(**model))


def load_profile_file(path: str | Path) -> ProfileFile:
    """The profile file at ``path``; ``ValueError`` naming the file for anything that is not one
    (read whole each time: some 10 kB, parsed in well under a millisecond)."""
    path = Path(path)
    raw = read_bounded(path, MAX_PROFILE_BYTES, "profile file")
    try:
        data = json.loads(raw)
    except (ValueError, RecursionError) as e:  # JSONDecodeError and UnicodeDecodeError are ValueErrors
        raise ValueError(f"{path}: not a JSON profile file ({str(e)[:80]})") from None
    try:
        return parse_profile(data)
    except ValueError as e:
        raise ValueError(f"{path}: {e}") from None
