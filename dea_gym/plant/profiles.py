"""The named plant profiles: ``nominal`` (exactly Eq. (1) with the paper's identified parameters,
ideal hardware) and the calibrated digital twins of the paper's rig (:data:`TWIN_MEMBERS`), built
from the committed data in ``dea_gym/data``: the rig's hardware (:data:`HARDWARE_DATA`) and each
twin's calibration (written by ``scripts/calibrate_twin.py``)."""

from __future__ import annotations

import hashlib
import json
from collections.abc import Mapping
from dataclasses import replace
from importlib.resources import files
from typing import Any

from dea_gym.hardware import DAC, Amplifier, Sensor
from dea_gym.physics.params import PAPER, MembraneParams
from dea_gym.plant.config import PlantConfig
from dea_gym.plant.disturbance import DISTURBANCES

HARDWARE_DATA = "hardware.json"
"""The rig's hardware as the twin models it, each value with its unit and source, in ``dea_gym/data``."""
TWIN_MEMBERS: dict[str, str] = {
    "twin": "twin.json",
    "twin-offset": "twin-offset.json",
    "twin-creep": "twin-creep.json",
}
"""The ensemble of twins, profile name -> its calibration in ``dea_gym/data`` (written by
``scripts/calibrate_twin.py``). Each reads what the paper cannot decide in its own way (the file's
``reading``); ``twin`` is the default."""
TWIN_FIELDS = ("mu", "M", "c", "visco_mu", "visco_tau", "sensor_noise", "sensor_offset", "sensor_latency")
"""The values of one twin member (fitted or fixed by its reading; the hardware is :data:`HARDWARE_DATA`'s)."""


def _data(name: str) -> dict[str, Any] | None:
    """The JSON file ``name`` of ``dea_gym/data`` (``None`` if absent); a clear error if corrupt."""
    resource = files("dea_gym") / "data" / name
    if not resource.is_file():
        return None
    try:
        return json.loads(resource.read_text())
    except ValueError as e:
        raise ValueError(
            f"{resource}: corrupt JSON ({e}); restore it from git or rerun scripts/calibrate_twin.py"
        ) from None


def load_hardware() -> dict[str, Any]:
    """The hardware values (SI units) of :data:`HARDWARE_DATA`, by name."""
    data = _data(HARDWARE_DATA)
    try:
        return {k: v["value"] for k, v in data.items() if isinstance(v, dict)}
    except (AttributeError, KeyError, TypeError) as e:
        raise ValueError(f"dea_gym/data/{HARDWARE_DATA}: every entry needs a 'value' ({e!r})") from None


HARDWARE = load_hardware()


def twin_config(
    values: Mapping[str, Any], hw: Mapping[str, Any] = HARDWARE, geometry: MembraneParams = PAPER
) -> PlantConfig:
    """The twin's structure filled with ``values`` (keys ``TWIN_FIELDS``; SI units): Eq. (1) with
    the geometry and permittivity of ``geometry`` (default the paper's), Maxwell branches, the
    rig's DAC (none if ``hw["dac_bits"]`` is ``None``), amplifier (first-order lag and slew limit),
    sensor resolution and breakdown field from the hardware ``hw``, and the sensor's latency, zero
    error and noise from ``values``."""
    missing = [k for k in TWIN_FIELDS if k not in values]
    if missing:
        raise ValueError(f"twin values miss {missing}; expected keys {list(TWIN_FIELDS)}")
    membrane = geometry.replace(
        mu=values["mu"],
        M=values["M"],
        c=values["c"],
        visco_mu=tuple(values["visco_mu"]),
        visco_tau=tuple(values["visco_tau"]),
    )
    return PlantConfig(
        membrane=membrane,
        amplifier=Amplifier(
            gain=hw["amp_gain"], v_max=hw["amp_v_max"], bandwidth=hw["amp_bandwidth"], slew_rate=hw["amp_slew_rate"]
        ),
        dac=None if hw["dac_bits"] is None else DAC(bits=int(hw["dac_bits"]), span=hw["dac_span"]),
        sensor=Sensor(
            noise=values["sensor_noise"],
            resolution=hw["sensor_resolution"],
            latency=int(values["sensor_latency"]),
            offset=values["sensor_offset"],
        ),
        breakdown_field=hw["breakdown_field"],
        substeps=4,
    )


def load_twin_values(member: str = "twin") -> dict[str, Any] | None:
    """The committed calibration of twin ``member`` (``None`` before the calibration script first
    wrote it)."""
    data = _data(TWIN_MEMBERS[member])
    if data is None:
        return None
    try:
        return dict(data["values"])
    except (KeyError, TypeError) as e:
        raise ValueError(
            f"dea_gym/data/{TWIN_MEMBERS[member]}: corrupt twin calibration ({e!r}); rerun scripts/calibrate_twin.py"
        ) from None


def twin_data_sha256(member: str = "twin") -> str:
    """sha256 over what defines twin ``member``: :data:`HARDWARE_DATA` and its calibration file (a
    model trained on the twin records it, so a test can tell when the twin changed under it)."""
    digest = hashlib.sha256()
    for name in (HARDWARE_DATA, TWIN_MEMBERS[member]):
        digest.update(name.encode() + b"\0" + (files("dea_gym") / "data" / name).read_bytes())
    return digest.hexdigest()


def twin_reading(member: str) -> str:
    """How twin ``member`` reads what the paper cannot decide (its calibration file's ``reading``)."""
    data = _data(TWIN_MEMBERS[member])
    return "" if data is None else str(data.get("reading", ""))


PROFILES: dict[str, PlantConfig] = {
    "nominal": PlantConfig(),
}
"""Named plant profiles: ``nominal`` (exactly Eq. (1), ideal hardware), the calibrated digital
twins of the paper's rig (:data:`TWIN_MEMBERS`; ``twin`` is the default), and the twin changed
beyond the training ranges (:data:`OUT_OF_DISTRIBUTION`) or disturbed (:data:`DISTURBED`)."""
for _member in TWIN_MEMBERS:
    if (_values := load_twin_values(_member)) is not None:
        PROFILES[_member] = twin_config(_values)


def _changed_twin(twin: PlantConfig, change: str) -> PlantConfig:
    """The twin's calibrated plant with one of :data:`OUT_OF_DISTRIBUTION`'s changes."""
    m, sensor, amp = twin.membrane, twin.sensor, twin.amplifier
    changes = {
        "ood-heavy": lambda: replace(twin, membrane=m.replace(M=1.3 * m.M)),
        "ood-aged": lambda: replace(twin, membrane=m.replace(mu=0.85 * m.mu)),
        "ood-visco": lambda: replace(twin, membrane=m.replace(visco_mu=tuple(2.0 * v for v in m.visco_mu))),
        "ood-slow-amp": lambda: replace(twin, amplifier=replace(amp, bandwidth=0.5 * amp.bandwidth)),
        "ood-noisy": lambda: replace(twin, sensor=replace(sensor, noise=2.0 * sensor.noise)),
        "ood-late": lambda: replace(twin, sensor=replace(sensor, latency=sensor.latency + 1)),
    }
    return changes[change]()


OUT_OF_DISTRIBUTION: dict[str, str] = {
    "ood-heavy": "the moving mass +30 % (training draws +-5 %)",
    "ood-aged": "an aged membrane: shear modulus -15 % (training draws +-10 %)",
    "ood-visco": "the viscoelastic branches' moduli x2 (training draws 0.8-1.2x)",
    "ood-slow-amp": "the amplifier's bandwidth x0.5 (training draws 0.7-1.4x)",
    "ood-noisy": "the sensor's noise x2 (training draws 0.7-1.3x)",
    "ood-late": "the sensor's latency +1 period (fixed in training)",
}
"""The plants of the benchmark's out-of-distribution track besides ``nominal``, name -> what differs
from the twin's calibrated plant: each changes one thing beyond the ranges the RL agents were
trained on (:data:`dea_gym.plant.DEFAULT_RANGES`)."""
DISTURBED: dict[str, str] = {f"twin+{name}": name for name in DISTURBANCES}
"""The plants of the benchmark's disturbance track, name -> its disturbance
(:data:`dea_gym.plant.DISTURBANCES`): the twin's calibrated plant, disturbed during the episode."""
if "twin" in PROFILES:
    PROFILES.update({name: _changed_twin(PROFILES["twin"], name) for name in OUT_OF_DISTRIBUTION})
    PROFILES.update({name: replace(PROFILES["twin"], disturbance=DISTURBANCES[d]) for name, d in DISTURBED.items()})
