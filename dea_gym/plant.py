"""The plant: the membrane physics wired to a voltage input, with named profiles and randomisation.

A :class:`PlantConfig` is everything that defines one plant instance (frozen, validated). Named
profiles give the configurations users refer to:

- ``nominal``: exactly Eq. (1) with the paper's identified parameters, ideal hardware;
- ``twin``, ``twin-offset``, ``twin-creep``: the calibrated digital twins of the paper's rig
  (:data:`TWIN_MEMBERS`), its hardware from ``dea_gym/data/hardware.json``.

:class:`Randomization` draws a new configuration around a profile from a numpy ``Generator``:
each listed field is multiplied by a factor drawn uniformly from its range.

:class:`Plant` holds the state of one instance (or of a batch, when the configuration's fields are
arrays) and advances it one control period at a time with the voltage held (zero-order hold),
through :mod:`dea_gym.kernels`: compiled when numba is installed, in Python otherwise, with the same
numbers.
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field, replace
from importlib.resources import files
from typing import Any

import numpy as np

from dea_gym import kernels
from dea_gym.hardware import DAC, Amplifier, Sensor
from dea_gym.physics import integrator, jit, model
from dea_gym.physics.model import FAILURES
from dea_gym.physics.params import PAPER, MembraneParams, check_range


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

    def __post_init__(self) -> None:
        if not isinstance(self.substeps, (int, np.integer)) or not 1 <= self.substeps <= 1000:
            raise ValueError(f"PlantConfig.substeps must be an integer in [1, 1000]; got {self.substeps!r}")
        check_range("PlantConfig.breakdown_field", self.breakdown_field, allow_inf=True)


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


def twin_config(values: Mapping[str, Any], hw: Mapping[str, Any] = HARDWARE) -> PlantConfig:
    """The twin's structure filled with ``values`` (keys ``TWIN_FIELDS``; SI units): Eq. (1) with
    the paper's geometry and permittivity, Maxwell branches, the rig's DAC, amplifier (first-order
    lag and slew limit), sensor resolution and breakdown field from the hardware ``hw``, and the
    sensor's latency, zero error and noise from ``values``."""
    missing = [k for k in TWIN_FIELDS if k not in values]
    if missing:
        raise ValueError(f"twin values miss {missing}; expected keys {list(TWIN_FIELDS)}")
    membrane = PAPER.replace(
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
        dac=DAC(bits=int(hw["dac_bits"]), span=hw["dac_span"]),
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
"""Named plant profiles: ``nominal`` (exactly Eq. (1), ideal hardware) and the calibrated digital
twins of the paper's rig (:data:`TWIN_MEMBERS`; ``twin`` is the default)."""
for _member in TWIN_MEMBERS:
    if (_values := load_twin_values(_member)) is not None:
        PROFILES[_member] = twin_config(_values)


def get_profile(name: str) -> PlantConfig:
    """The plant profile called ``name``; a clear error lists the names otherwise."""
    try:
        return PROFILES[name]
    except KeyError:
        raise ValueError(f"plant must be one of {sorted(PROFILES)}; got {name!r}") from None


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
        n_branches = config.membrane.n_branches
        bounds = self._bounds.get(n_branches)
        if bounds is None:
            counts = {
                name: n_branches if name.startswith("visco") else 1 for name in RANDOMIZABLE if name in self.ranges
            }
            low, high = (np.repeat([self.ranges[n][end] for n in counts], list(counts.values())) for end in (0, 1))
            bounds = self._bounds[n_branches] = (low, high - low)
        low, span = bounds
        return low + span * rng.random(len(low))  # rng.uniform's numbers, without its broadcasting cost

    def apply(self, config: PlantConfig, factors: np.ndarray) -> PlantConfig:
        """``config`` with its values scaled by ``factors`` from :meth:`draw`; with factors of
        shape ``(len, n)`` (a column per draw), the batch of ``n`` configurations."""
        factors = iter(
            factors.tolist() if factors.ndim == 1 else factors
        )  # one draw: Python floats, as the scalar paths take

        def scale(name: str, value):
            if name not in self.ranges:
                return value
            if isinstance(value, tuple):
                return tuple(v * next(factors) for v in value)
            return value * next(factors)

        m = config.membrane
        membrane = m.replace(**{n: scale(n, getattr(m, n)) for n in RANDOMIZABLE if hasattr(m, n)})
        sensor = replace(
            config.sensor,
            noise=scale("sensor_noise", config.sensor.noise),
            offset=scale("sensor_offset", config.sensor.offset),
        )
        amplifier = replace(config.amplifier, bandwidth=scale("amp_bandwidth", config.amplifier.bandwidth))
        return replace(config, membrane=membrane, sensor=sensor, amplifier=amplifier)

    def check(self, config: PlantConfig) -> None:
        """``ValueError`` if a draw around ``config`` can be an invalid plant (e.g. a prestretch
        scaled below 1). Builds the plants at every range's low end and at every range's high end:
        each constraint on a plant is monotonic in each scaled field, so these are the extremes."""
        for end, name in ((0, "low"), (1, "high")):
            try:
                self.sample(config, _RangeEnd(end))  # type: ignore[arg-type]
            except ValueError as e:
                raise ValueError(
                    f"randomize: the plant at the {name} ends of the ranges {self.ranges} is invalid: {e}"
                ) from None


class _RangeEnd:
    """Stands in for the generator of :meth:`Randomization.sample`: every draw is a range's low
    (``end = 0``) or high (``end = 1``) end."""

    def __init__(self, end: int) -> None:
        self.end = end

    def random(self, size: int) -> np.ndarray:
        return np.full(size, float(self.end))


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


class Plant:
    """The state of one plant instance, or of a batch when the configuration has array fields.

    ``step`` takes the demanded amplifier output (V) and holds the DAC output over the period;
    ``measure`` reads the sensor. A plant that failed keeps its last physical state.
    """

    def __init__(self, config: PlantConfig, rng: np.random.Generator | None = None) -> None:
        self.config = config
        self.p = config.membrane
        self.batch_shape: tuple[int, ...] = np.broadcast_shapes(
            *(np.shape(getattr(self.p, f)) for f in MembraneParams.field_names() if not f.startswith("visco")),
            *(np.shape(v) for v in (*self.p.visco_mu, *self.p.visco_tau)),
            np.shape(config.sensor.noise),
        )
        self._compiled = jit.ENABLED and self.p.n_branches <= kernels.MAX_COMPILED_BRANCHES and not self.p.gent
        self._dynamic = config.amplifier.dynamic
        self.reset(rng)

    def reset(self, rng: np.random.Generator | None = None) -> None:
        """Back to rest at the prestretch, every branch relaxed, no voltage. ``rng`` draws the
        sensor noise (default: a fixed seed)."""
        self.rng = rng if rng is not None else np.random.default_rng(0)
        lam0 = np.full(self.batch_shape, self.p.prestretch1) if self.batch_shape else self.p.prestretch1
        self.state = self._as_state(model.rest_state(self.p, lam0))
        self._x = self._displacement()
        self.voltage = 0.0 * lam0
        self.failure: str | None = None
        self.failure_code = np.zeros(self.batch_shape, dtype=np.int8) if self.batch_shape else 0
        self._past = [self._x] * (self.config.sensor.latency + 1)
        """The sensor's delay line: the displacements of the last ``latency + 1`` periods, the
        oldest at ``_head``, where the next one is written (for a batch, an array of one row each)."""
        if self.batch_shape:
            self._past = np.array(self._past)
        self._head = 0
        self._parameters_changed()

    def _as_state(self, state: tuple):
        """The state as the plant keeps it: a tuple of floats for one plant, an array of shape
        ``(n, batch)`` for a batch."""
        return np.array(state, dtype=float) if self.batch_shape else tuple(float(v) for v in state)

    def _parameters_changed(self, rows: np.ndarray | None = None) -> None:
        """Update what was derived from the parameters, which may have been rewritten in place: for
        every member, or only for the members ``rows`` of a batch."""
        size = self.batch_shape[0] if self.batch_shape else 1
        if rows is None:
            self._periods: dict[float, tuple[Any, Any, kernels.Rig, tuple]] = {}
            self._constants = kernels.pack(self.p, size) if self._compiled else None
            self._zeros = (0.0,) * len(self.state)  # the state's length, as the batch kernel compiles for it
            self._next = np.empty_like(self.state) if self.batch_shape else None  # the batch kernel's scratch
            self._drives = np.empty((3, *self.batch_shape)) if self.batch_shape else None
            return
        if self._compiled:
            self._constants[:, rows] = kernels.pack(self.p, size, rows)
        if self._dynamic:
            amp = self.config.amplifier
            amp = replace(amp, bandwidth=np.broadcast_to(amp.bandwidth, self.batch_shape)[rows])
            for dt, (table, end, *_) in self._periods.items():
                table[..., rows], end[rows] = self._decays(dt, amp, (len(rows),))

    def _period(self, dt: float) -> tuple[Any, Any, kernels.Rig, tuple]:
        """The amplifier's decays at the RK4 stage times of a period ``dt`` (rows of
        :func:`integrator.stage_times`) and at its end, and the rig's numbers for such a period (also
        as a plain tuple, as the kernels take them), remembered: every period has the same, and the
        exponential is the costliest part of a stage."""
        period = self._periods.get(dt)
        if period is None:
            amp, dac = self.config.amplifier, self.config.dac
            rig = kernels.Rig(
                gain=float(amp.gain),
                lsb=0.0 if dac is None else float(dac.lsb),
                v_max=float(amp.v_max),
                slew=float(amp.slew_rate * dt),
                dynamic=self._dynamic,
                breakdown_field=float(self.config.breakdown_field),
            )
            period = self._periods[dt] = (*self._decays(dt, amp, self.batch_shape), rig, tuple(rig))
        return period

    def _decays(self, dt: float, amp: Amplifier, shape: tuple[int, ...]) -> tuple[Any, Any]:
        """:meth:`_period` for ``amp`` (one plant, or a batch of ``shape``: one column per member)."""
        times = integrator.stage_times(dt, self.config.substeps)
        if shape:  # every stage time at once: shape (substeps, 3, *shape)
            if not self._dynamic:
                return np.zeros((len(times), 3, *shape)), np.zeros(shape)
            table = amp.decay(np.array(times).reshape(len(times), 3, *([1] * len(shape))))
            return np.array(np.broadcast_to(table, (len(times), 3, *shape))), np.array(
                np.broadcast_to(amp.decay(dt), shape)
            )
        decay = lambda t: float(amp.decay(t)) if self._dynamic else 0.0  # noqa: E731  ideal: at the demand
        table = [tuple(decay(t) for t in row) for row in times]
        return (np.array(table) if self._compiled else table), decay(dt)

    def reset_members(self, mask: np.ndarray) -> None:
        """Back to rest for the members of a batch where ``mask`` is true, as :meth:`reset` does for
        all (their parameters, arrays of the configuration, may have been rewritten in place)."""
        rows = np.flatnonzero(mask)
        self.state[:, rows] = np.array(
            model.rest_state(self.p, np.broadcast_to(self.p.prestretch1, self.batch_shape)[rows])
        )
        self.voltage = np.where(mask, 0.0, self.voltage)
        self.failure_code = np.where(mask, 0, self.failure_code).astype(np.int8)
        x = self._x = self._displacement()
        self._past[:, rows] = x[rows]
        self._parameters_changed(rows)

    @property
    def x(self):
        """True displacement of the mass, m."""
        return self._x

    def _displacement(self):
        x = model.displacement(self.state[0], self.p)
        return x if self.batch_shape else float(x)

    def step(self, command, dt: float) -> None:
        """Demand ``command`` volts from the amplifier, held for ``dt`` s (zero-order hold): the DAC
        quantises it and the amplifier limits it to ``[0, v_max]`` (:func:`kernels.drive`).

        A step that ends in a failure (field above ``breakdown_field``, Part B slack or a
        non-finite state) sets ``failure`` (``failure_code`` for a batch); a failed plant no
        longer moves, and a non-finite step is discarded, so the state is always finite.
        """
        if self.failure is not None:
            return
        decays, end_decay, rig, rig_values = self._period(dt)
        h = dt / self.config.substeps
        if self.batch_shape and self._compiled:
            n = self.batch_shape[0]
            x = self._x = np.empty(n)  # a new array: the last step's may still be read
            kernels.step_batch(
                self.state,
                self.voltage,
                self.failure_code,
                _members(command, n),
                decays,
                end_decay,
                self._constants,
                rig_values,
                h,
                self._zeros,
                self._past,
                self._head,
                x,
                self._drives,
                self._next,
            )
        elif self.batch_shape:
            v0, u = kernels.drive(np.asarray(command, dtype=float), self.voltage, rig)
            v = integrator.lagged(v0, u, end_decay)
            new = integrator.advance(tuple(self.state), v0, u, decays, self.p, h)
            code = model.failure_code(new[0], new[1], v, self.p, rig.breakdown_field)
            failed_before = self.failure_code > 0
            keep = failed_before | (code == 3)
            self.failure_code = np.where(failed_before, self.failure_code, code).astype(np.int8)
            np.copyto(self.state, np.array(new), where=~keep)
            self.voltage = np.where(keep, self.voltage, v)
            x = self._x = self._displacement()
            self._past[self._head] = x
        else:
            if self._compiled:
                new, v, code = kernels.step_one(
                    self.state, self.voltage, float(command), decays, end_decay, self._constants, rig_values, h
                )
            else:
                v0, u = kernels.drive(float(command), self.voltage, rig)
                v = integrator.lagged(v0, u, end_decay)
                new = integrator.advance(self.state, v0, u, decays, self.p, h)
                code = int(model.failure_code(new[0], new[1], v, self.p, rig.breakdown_field))
            if code == 3:
                self.failure, self.failure_code = "numerical", 3
                return
            if code:
                self.failure, self.failure_code = FAILURES[code - 1], code
            self.state, self.voltage = new, v
            self._x = self._past[self._head] = self._displacement()
        self._head = (self._head + 1) % len(self._past)

    @property
    def delayed(self):
        """The displacement that the sensor reads now, ``latency`` periods old, m."""
        return self._past[self._head]

    def measure(self):
        """One sensor reading of the displacement, m."""
        return self.config.sensor.read(self._past[self._head], self.rng)


def _members(values, n: int) -> np.ndarray:
    """``values`` as a contiguous float array of one value per member, as the kernels take them."""
    if type(values) is np.ndarray and values.shape == (n,) and values.dtype == np.float64 and values.flags.c_contiguous:
        return values
    return np.ascontiguousarray(np.broadcast_to(values, (n,)), dtype=float)


@dataclass
class Response:
    """Samples at the end of each control period: true and measured displacement (m) and the
    applied voltage (V); arrays of shape ``(n_steps,)``, or ``(n_steps, batch)`` for a batch."""

    t: np.ndarray
    x: np.ndarray
    x_meas: np.ndarray
    voltage: np.ndarray


def run_open_loop(config: PlantConfig, voltages, dt: float, rng: np.random.Generator | int = 0) -> Response:
    """Demand one voltage per period of ``dt`` from a fresh plant at rest, open loop, and record it.

    A failed plant (e.g. breakdown) holds its last state for the rest of the record.
    """
    plant = Plant(config, rng=np.random.default_rng(rng) if isinstance(rng, int) else rng)
    shape = (len(voltages), *plant.batch_shape)
    x, x_meas, v = np.empty(shape), np.empty(shape), np.empty(shape)
    for k, u in enumerate(voltages):
        plant.step(u, dt)
        x[k], x_meas[k], v[k] = plant.x, plant.measure(), plant.voltage
    return Response(t=(np.arange(len(voltages)) + 1) * dt, x=x, x_meas=x_meas, voltage=v)
