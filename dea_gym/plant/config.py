"""What defines one plant instance (:class:`PlantConfig`), and the effects a profile adds to Eq. (1)
(:data:`EFFECTS`), each of which :func:`without_effects` takes out."""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, replace

import numpy as np

from dea_gym.hardware import DAC, Amplifier, Sensor
from dea_gym.physics.params import PAPER, MembraneParams, check_range, replace_unchecked
from dea_gym.plant.disturbance import Disturbance


@dataclass(frozen=True)
class PlantConfig:
    """One plant instance: the membrane, the rig around it and how it is simulated.

    Fields of ``membrane`` (and ``sensor.noise``) may be arrays of one shape ``(n,)``: a batch of
    ``n`` plants that :class:`Plant` steps together through the same code.
    """

    membrane: MembraneParams = PAPER
    """Physical parameters (the plant's hidden truth; agents must not read them)."""
    amplifier: Amplifier = Amplifier()
    """High-voltage amplifier (default: ideal x1000, 0-10 kV)."""
    dac: DAC | None = None
    """Analog output quantisation (``None``: ideal)."""
    sensor: Sensor = Sensor()
    """Displacement sensor (default: exact)."""
    breakdown_field: float = math.inf
    """True field Phi lam1A lam2p / H (V/m) above which the membrane breaks down; inf: never."""
    substeps: int = 8
    """RK4 substeps per control period (8 at 1 ms keeps the error below 1 nm; see the tests)."""
    disturbance: Disturbance | None = None
    """What happens to the plant during an episode (a load, a drifting sensor zero, a mass change);
    ``None``: nothing, as in the paper."""

    def __post_init__(self) -> None:
        if not isinstance(self.substeps, (int, np.integer)) or not 1 <= self.substeps <= 1000:
            raise ValueError(f"PlantConfig.substeps must be an integer in [1, 1000]; got {self.substeps!r}")
        check_range("PlantConfig.breakdown_field", self.breakdown_field, allow_inf=True)
        if self.disturbance is not None and not isinstance(self.disturbance, Disturbance):
            raise ValueError(
                f"PlantConfig.disturbance must be None or a dea_gym.plant.Disturbance; got {self.disturbance!r:.60}"
            )

    def batch(self, n: int) -> PlantConfig:
        """``n`` copies of this plant as one batch configuration (its mass an array of ``n``; a
        :class:`dea_gym.plant.Plant` broadcasts every other field to it and can then give each member
        parameters of its own, :meth:`dea_gym.plant.Plant.set_members`)."""
        mass = np.full(n, self.membrane.M, dtype=np.float64)  # this plant's mass, valid: no checks again
        return replace(self, membrane=replace_unchecked(self.membrane, M=mass))

    @property
    def batch_shape(self) -> tuple[int, ...]:
        """``()`` for one plant; ``(n,)`` for a batch of ``n`` (the shape of its array fields)."""
        m = self.membrane
        return np.broadcast_shapes(
            *(np.shape(getattr(m, f)) for f in MembraneParams.field_names() if not f.startswith("visco")),
            *(np.shape(v) for v in (*m.visco_mu, *m.visco_tau)),
            np.shape(self.sensor.noise),
        )


EFFECTS = (
    "viscoelastic",
    "amplifier_dynamics",
    "dac",
    "sensor_noise",
    "sensor_offset",
    "sensor_resolution",
    "sensor_latency",
    "breakdown",
)
"""What a profile adds to Eq. (1), by name: each can be switched off (:func:`without_effects`; the
keyword options of ``DEAActuator-v0``)."""


def without_effects(config: PlantConfig, effects: Iterable[str]) -> PlantConfig:
    """``config`` with each of ``effects`` (names of :data:`EFFECTS`) taken out:

    - ``viscoelastic``: no Maxwell branches (the membrane is Eq. (1)'s neo-Hookean spring);
    - ``amplifier_dynamics``: no first-order lag and no slew limit (gain and 0-10 kV stay);
    - ``dac``: an ideal analog output (no 16-bit steps);
    - ``sensor_noise``, ``sensor_offset``, ``sensor_resolution``, ``sensor_latency``: a sensor
      without white noise, zero error, input quantisation or delay;
    - ``breakdown``: the membrane never breaks down (loss of tension still ends an episode).

    An effect the profile does not have (e.g. any of them on ``nominal``) leaves it unchanged."""
    off = set(effects)
    unknown = sorted(off - set(EFFECTS))
    if unknown:
        raise ValueError(f"unknown effects {unknown}; the effects are {list(EFFECTS)}")
    membrane = config.membrane.replace(visco_mu=(), visco_tau=()) if "viscoelastic" in off else config.membrane
    amplifier = config.amplifier
    if "amplifier_dynamics" in off:
        amplifier = replace(amplifier, bandwidth=math.inf, slew_rate=math.inf)
    sensor = replace(
        config.sensor,
        noise=0.0 if "sensor_noise" in off else config.sensor.noise,
        offset=0.0 if "sensor_offset" in off else config.sensor.offset,
        resolution=0.0 if "sensor_resolution" in off else config.sensor.resolution,
        latency=0 if "sensor_latency" in off else config.sensor.latency,
    )
    return replace(
        config,
        membrane=membrane,
        amplifier=amplifier,
        dac=None if "dac" in off else config.dac,
        sensor=sensor,
        breakdown_field=math.inf if "breakdown" in off else config.breakdown_field,
    )
