"""Randomised plants: :class:`Randomization` draws a new configuration around a profile from a numpy
``Generator``, each listed field multiplied by a factor drawn uniformly from its range."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, replace

import numpy as np

from dea_gym.physics.params import check_range, replace_unchecked
from dea_gym.plant.config import PlantConfig

RANDOMIZABLE = (
    "mu",
    "eps",
    "M",
    "c",
    "H",
    "L1",
    "L2",
    "prestretch1",
    "prestretch2",
    "visco_mu",
    "visco_tau",
    "sensor_noise",
    "sensor_offset",
    "amp_bandwidth",
)
"""What a :class:`Randomization` may scale: membrane fields, the viscoelastic branches' moduli and
times (each branch by its own factor), the sensor's noise and zero error, and the amplifier's
bandwidth. Factors are drawn in this order and applied in it."""

DEFAULT_RANGES: dict[str, tuple[float, float]] = {
    "mu": (0.9, 1.1),
    "eps": (0.9, 1.1),
    "M": (0.95, 1.05),
    "c": (0.8, 1.2),
    "H": (0.95, 1.05),
    "prestretch1": (0.98, 1.02),
    "prestretch2": (0.98, 1.02),
    "visco_mu": (0.8, 1.2),
    "visco_tau": (0.8, 1.25),
    "sensor_noise": (0.7, 1.3),
    "sensor_offset": (0.5, 1.5),
    "amp_bandwidth": (0.7, 1.4),
}
"""Default scale ranges: the spread one expects between membranes cut from one sheet, mounted on
rigs like the paper's. Effects a profile leaves off (no branches, no noise, an ideal amplifier)
stay off."""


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
        object.__setattr__(self, "_bounds", {})  # the lows and spans of a draw, by number of branches

    def sample(self, config: PlantConfig, rng: np.random.Generator) -> PlantConfig:
        """A configuration drawn around ``config``: :meth:`apply` of :meth:`draw`."""
        return self.apply(config, self.draw(config, rng))

    def draw(self, config: PlantConfig, rng: np.random.Generator) -> np.ndarray:
        """The scale factors of one draw around ``config``, one per scaled value in a fixed order
        (``RANDOMIZABLE``'s, each branch on its own), so one seed gives one plant whatever the
        order of the ranges."""
        low, span = self._bounds_for(config)
        return low + span * rng.random(len(low))  # rng.uniform's numbers, without its broadcasting cost

    def _bounds_for(self, config: PlantConfig) -> tuple[np.ndarray, np.ndarray]:
        """The lows and spans of the factors of a draw around ``config`` (:meth:`draw`'s order),
        remembered by the number of branches."""
        n_branches = config.membrane.n_branches
        bounds = self._bounds.get(n_branches)
        if bounds is None:
            counts = {
                name: n_branches if name.startswith("visco") else 1 for name in RANDOMIZABLE if name in self.ranges
            }
            low, high = (np.repeat([self.ranges[n][end] for n in counts], list(counts.values())) for end in (0, 1))
            bounds = self._bounds[n_branches] = (low, high - low)
        return bounds

    def apply(self, config: PlantConfig, factors: np.ndarray, checked: bool = True) -> PlantConfig:
        """``config`` with its values scaled by ``factors`` from :meth:`draw`; with factors of
        shape ``(len, n)`` (a column per draw), the batch of ``n`` configurations. ``checked=False``
        skips the checks of the new configuration, for factors from :meth:`draw` around a
        ``config`` that :meth:`check` accepted (every such draw is valid): the envs' resets."""
        factors = iter(
            factors.tolist() if factors.ndim == 1 else factors
        )  # one draw: Python floats, as the scalar paths take

        def scale(name: str, value):
            if name not in self.ranges:
                return value
            if isinstance(value, tuple):
                return tuple(v * next(factors) for v in value)
            return value * next(factors)

        new = replace if checked else replace_unchecked
        m = config.membrane
        membrane = new(m, **{n: scale(n, getattr(m, n)) for n in RANDOMIZABLE if hasattr(m, n)})
        sensor = new(
            config.sensor,
            noise=scale("sensor_noise", config.sensor.noise),
            offset=scale("sensor_offset", config.sensor.offset),
        )
        amplifier = new(config.amplifier, bandwidth=scale("amp_bandwidth", config.amplifier.bandwidth))
        return new(config, membrane=membrane, sensor=sensor, amplifier=amplifier)

    def check(self, config: PlantConfig) -> None:
        """``ValueError`` if a draw around ``config`` can be an invalid plant (e.g. a prestretch
        scaled below 1). Builds the plants at every range's low end and at every range's high end:
        each constraint on a plant is monotonic in each scaled field, so these are the extremes."""
        low, span = self._bounds_for(config)
        for factors, name in ((low, "low"), (low + span, "high")):
            try:
                self.apply(config, factors)
            except ValueError as e:
                raise ValueError(
                    f"randomize: the plant at the {name} ends of the ranges {self.ranges} is invalid: {e}"
                ) from None


RandomizeArg = bool | None | Mapping[str, tuple[float, float]] | Randomization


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
