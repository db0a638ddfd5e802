"""The plant: the membrane physics wired to a voltage input, with named profiles and randomisation.

A :class:`PlantConfig` is everything that defines one plant instance (frozen, validated). Named
profiles give the configurations users refer to:

- ``nominal``: exactly Eq. (1) with the paper's identified parameters, ideal hardware.

:class:`Randomization` draws a new configuration around a profile from a numpy ``Generator``:
each listed field is multiplied by a factor drawn uniformly from its range.

:class:`Plant` holds the state of one instance (or of a batch, when the configuration's fields are
arrays) and advances it one control period at a time with the voltage held (zero-order hold).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any, Mapping, Union

import numpy as np

from dea_gym.physics import model
from dea_gym.physics.integrator import rk4
from dea_gym.physics.params import PAPER, MembraneParams, check_range

V_MAX = 10e3
"""Output limit of the paper's Trek 10/40A amplifier, V."""


@dataclass(frozen=True)
class PlantConfig:
    """One plant instance: the membrane and how it is simulated."""

    membrane: MembraneParams = PAPER
    """Physical parameters (the plant's hidden truth; agents must not read them)."""
    substeps: int = 8
    """RK4 substeps per control period (8 at 1 ms keeps the error below 1 nm; see the tests)."""
    breakdown_field: float = math.inf
    """True field Phi lam1A lam2p / H (V/m) above which the membrane breaks down; inf: never."""

    def __post_init__(self) -> None:
        if not isinstance(self.substeps, (int, np.integer)) or not 1 <= self.substeps <= 1000:
            raise ValueError(f"PlantConfig.substeps must be an integer in [1, 1000]; got {self.substeps!r}")
        check_range("PlantConfig.breakdown_field", self.breakdown_field, allow_inf=True)


PROFILES: dict[str, PlantConfig] = {
    "nominal": PlantConfig(),
}
"""Named plant profiles."""


def get_profile(name: str) -> PlantConfig:
    """The plant profile called ``name``; a clear error lists the names otherwise."""
    try:
        return PROFILES[name]
    except KeyError:
        raise ValueError(f"plant must be one of {sorted(PROFILES)}; got {name!r}") from None


RANDOMIZABLE = ("mu", "eps", "M", "c", "H", "L1", "L2", "prestretch1", "prestretch2")
"""Membrane fields whose scale a :class:`Randomization` may draw."""

DEFAULT_RANGES: dict[str, tuple[float, float]] = {
    "mu": (0.9, 1.1),
    "eps": (0.9, 1.1),
    "M": (0.95, 1.05),
    "c": (0.8, 1.2),
    "H": (0.95, 1.05),
    "prestretch1": (0.98, 1.02),
    "prestretch2": (0.98, 1.02),
}
"""Default scale ranges: the spread one expects between membranes cut from one sheet."""


@dataclass(frozen=True)
class Randomization:
    """Multiplicative ranges ``{field: (low, high)}``: each draw scales the profile's value of the
    field by a factor uniform in ``[low, high]`` (``0 < low <= high <= 10``). Fields not listed keep
    the profile's value."""

    ranges: Mapping[str, tuple[float, float]] = field(default_factory=lambda: dict(DEFAULT_RANGES))

    def __post_init__(self) -> None:
        ranges = dict(self.ranges)
        for name, bounds in ranges.items():
            if name not in RANDOMIZABLE:
                raise ValueError(f"randomize: unknown field {name!r}; allowed fields are {list(RANDOMIZABLE)}")
            try:
                low, high = (float(b) for b in bounds)
            except (TypeError, ValueError):
                raise ValueError(f"randomize[{name!r}] must be a pair (low, high); got {bounds!r}") from None
            check_range(f"randomize[{name!r}] low", low, high=10.0)
            check_range(f"randomize[{name!r}] high", high, low=low, high=10.0, low_inclusive=True)
            ranges[name] = (low, high)
        object.__setattr__(self, "ranges", ranges)

    def sample(self, config: PlantConfig, rng: np.random.Generator) -> PlantConfig:
        """A configuration drawn around ``config``. Fields are drawn in a fixed order, so one seed
        gives one plant whatever the order of the ranges."""
        changes: dict[str, Any] = {}
        for name in RANDOMIZABLE:
            if name in self.ranges:
                low, high = self.ranges[name]
                changes[name] = getattr(config.membrane, name) * float(rng.uniform(low, high))
        return replace(config, membrane=config.membrane.replace(**changes))


RandomizeArg = Union[bool, None, Mapping[str, tuple[float, float]], Randomization]


def as_randomization(randomize: RandomizeArg) -> Randomization | None:
    """Read the env's ``randomize`` argument: ``False``/``None`` (off), ``True`` (default ranges),
    a dict of ranges or a :class:`Randomization`."""
    if randomize is None or randomize is False:
        return None
    if randomize is True:
        return Randomization()
    if isinstance(randomize, Randomization):
        return randomize
    if isinstance(randomize, Mapping):
        return Randomization(randomize)
    raise ValueError(f"randomize must be a bool, a dict of ranges or a Randomization; got {randomize!r}")


class Plant:
    """The state of one plant instance (or of a batch, when ``config.membrane`` has array fields)."""

    def __init__(self, config: PlantConfig) -> None:
        self.config = config
        self.p = config.membrane
        self.reset()

    def reset(self) -> None:
        """Back to rest at the prestretch, with every branch relaxed."""
        self.state = model.rest_state(self.p)
        self.voltage = 0.0
        self.failure: str | None = None

    @property
    def x(self):
        """True displacement of the mass, m."""
        return model.displacement(self.state[0], self.p)

    def step(self, voltage, dt: float) -> None:
        """Hold ``voltage`` (V, already limited to the amplifier's range) for ``dt`` s.

        Sets ``failure`` to ``"breakdown"``, ``"loss_of_tension"`` or ``"numerical"`` when the step
        ends in one; the state then stays at its last physical value.
        """
        p = self.p
        new = rk4(lambda s: model.derivatives(s, voltage, p), self.state, dt, self.config.substeps)
        lam = new[0]
        if not math.isfinite(lam) or not math.isfinite(new[1]):
            self.failure = "numerical"
            return
        self.voltage = voltage
        if lam <= 0.0 or model.part_b_tension(lam, p) <= 0.0:
            self.failure = "loss_of_tension"
        elif model.electric_field(voltage, lam, p) > self.config.breakdown_field:
            self.failure = "breakdown"
        self.state = new
