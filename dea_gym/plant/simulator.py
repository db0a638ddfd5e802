"""The :class:`Plant`: the state of one plant instance (or of a batch) advanced one control period
at a time with the voltage held (zero-order hold), through :mod:`dea_gym.plant.period`: compiled
when numba is installed, in Python otherwise, with the same numbers; and :func:`run_open_loop`,
which records a plant's response to a voltage sequence."""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from dea_gym.hardware import Amplifier, sensor_reading
from dea_gym.physics import integrator, jit, model
from dea_gym.physics.model import FAILURES
from dea_gym.physics.params import replace_unchecked
from dea_gym.plant import period
from dea_gym.plant.config import PlantConfig

_MASS = period.SCALARS.index("M")
"""The row of the moving mass in a plant's packed parameters (:func:`period.pack`)."""


class Plant:
    """The state of one plant instance, or of a batch when the configuration has array fields.

    ``step`` takes the demanded amplifier output (V) and holds the DAC output over the period;
    ``measure`` reads the sensor. A plant that failed keeps its last physical state.

    One plant keeps its state as a tuple of Python floats, which is what makes a scalar env's step
    cheap; a batch keeps an array of shape ``(n, batch)``. The stepper for the one or the other,
    compiled or in Python, is chosen when the plant is built. :attr:`membrane` is what the physics
    reads of the membrane: the :class:`~dea_gym.physics.params.MembraneParams` of one plant, or a
    :class:`period.MembraneNumbers` of arrays for a batch (views of :attr:`packed`, the parameters
    as :func:`period.pack` lays them out for the compiled kernels). A batch owns its members'
    parameters: :attr:`packed`, :attr:`sensor_noise`,
    :attr:`sensor_offset` and :attr:`amp_bandwidth`, copied from the configuration and rewritten
    member by member by :meth:`set_members` (the configuration itself is never written).

    A configuration's :class:`~dea_gym.plant.Disturbance` runs on :attr:`elapsed`, the periods since
    each member's reset: its load goes into every period's physics, its mass step rewrites the mass
    (of the plant's own parameters), and its drift is added to the sensor's zero error.
    """

    def __init__(self, config: PlantConfig, rng: np.random.Generator | None = None) -> None:
        self.config = config
        self.batch_shape: tuple[int, ...] = config.batch_shape
        m, amp, sensor = config.membrane, config.amplifier, config.sensor
        self._compiled = jit.ENABLED and period.compilable(m)
        self._dynamic = amp.dynamic
        if self.batch_shape:
            shape = self.batch_shape
            self.packed = period.pack(m, shape[0])
            self.membrane = period.membrane_views(self.packed, m.n_branches)
            self._mass = self.packed[_MASS].copy()  # each member's mass before any mass step
            self.sensor_noise, self.sensor_offset, self.amp_bandwidth = (
                np.array(np.broadcast_to(np.asarray(v, dtype=float), shape))
                for v in (sensor.noise, sensor.offset, amp.bandwidth)
            )
            self._step = self._step_batch_compiled if self._compiled else self._step_batch_python
        else:
            self.packed = period.pack(m) if self._compiled else None
            self.membrane = m
            self.sensor_noise, self.sensor_offset, self.amp_bandwidth = sensor.noise, sensor.offset, amp.bandwidth
            self._step = self._step_one_compiled if self._compiled else self._step_one_python
        self._periods: dict[float, tuple[Any, Any, period.Rig, tuple]] = {}
        self.disturbance = config.disturbance
        self._dt = 0.0  # the control period, from the first step on (the disturbance's clock)
        self.reset(rng)

    def reset(self, rng: np.random.Generator | None = None) -> None:
        """Back to rest at the prestretch, every branch relaxed, no voltage. ``rng`` draws the
        sensor noise (default: a fixed seed)."""
        self.rng = rng if rng is not None else np.random.default_rng(0)
        lam0 = np.array(self.membrane.prestretch1) if self.batch_shape else self.membrane.prestretch1
        rest = model.rest_state(self.membrane, lam0)
        self.state = np.array(rest, dtype=float) if self.batch_shape else tuple(float(v) for v in rest)
        self._x = self._displacement()
        self.voltage = 0.0 * lam0
        self.failure: str | None = None
        self.failure_code = np.zeros(self.batch_shape, dtype=np.int8) if self.batch_shape else 0
        self._past = [self._x] * (self.config.sensor.latency + 1)
        """The sensor's delay line: the displacements of the last ``latency + 1`` periods, the
        oldest at ``_head``, where the next one is written (for a batch, an array of one row each)."""
        if self.batch_shape:
            self._past = np.array(self._past)
            self._next = np.empty_like(self.state)  # the batch kernel's scratch
            self._drives = np.empty((3, *self.batch_shape))
        self._zeros = (0.0,) * len(self.state)  # the state's length, as the batch kernel compiles for it
        self._head = 0
        self.elapsed = np.zeros(self.batch_shape, dtype=np.int64) if self.batch_shape else 0
        """Control periods since the reset (of each member of a batch)."""
        self._load = np.zeros(self.batch_shape) if self.batch_shape else 0.0
        self._mass_stepped = np.zeros(self.batch_shape, dtype=bool) if self.batch_shape else False
        self._set_mass(self._mass if self.batch_shape else self.config.membrane.M)

    def _set_mass(self, mass, rows: np.ndarray | None = None) -> None:
        """The moving mass (kg) of the plant, or of the members ``rows`` of a batch."""
        if self.batch_shape:
            self.packed[_MASS, slice(None) if rows is None else rows] = mass
        elif mass != self.membrane.M:
            self.membrane = self.membrane.replace(M=mass)
            if self.packed is not None:
                self.packed[_MASS, 0] = mass

    def set_members(self, rows: np.ndarray, drawn: PlantConfig) -> None:
        """Give the members ``rows`` of a batch the parameters of ``drawn``, a batch configuration of
        ``len(rows)`` members with the same structure (its membrane, sensor noise and zero error,
        amplifier bandwidth); call :meth:`reset_members` for them next."""
        self.packed[:, rows] = period.pack(drawn.membrane, len(rows))
        self._mass[rows] = self.packed[_MASS, rows]
        self.sensor_noise[rows] = drawn.sensor.noise
        self.sensor_offset[rows] = drawn.sensor.offset
        self.amp_bandwidth[rows] = drawn.amplifier.bandwidth
        if self._dynamic:
            amp = replace_unchecked(self.config.amplifier, bandwidth=self.amp_bandwidth[rows])  # drawn's values: valid
            for dt, (table, end, *_) in self._periods.items():
                table[..., rows], end[rows] = self._decays(dt, amp, (len(rows),))

    def reset_members(self, mask: np.ndarray) -> None:
        """Back to rest for the members of a batch where ``mask`` is true, as :meth:`reset` does for all."""
        rows = np.flatnonzero(mask)
        stepped = rows[self._mass_stepped[rows]]
        if stepped.size:
            self._set_mass(self._mass[stepped], stepped)
            self._mass_stepped[stepped] = False
        self.elapsed[rows] = 0
        self.state[:, rows] = np.array(model.rest_state(self.membrane, self.membrane.prestretch1[rows]))
        self.voltage = np.where(mask, 0.0, self.voltage)
        self.failure_code = np.where(mask, 0, self.failure_code).astype(np.int8)
        x = self._x = self._displacement()
        self._past[:, rows] = x[rows]

    def _period(self, dt: float) -> tuple[Any, Any, period.Rig, tuple]:
        """The amplifier's decays at the RK4 stage times of a period ``dt`` (rows of
        :func:`integrator.stage_times`) and at its end, and the rig's numbers for such a period (also
        as a plain tuple, as the kernels take them), remembered: every period has the same, and the
        exponential is the costliest part of a stage."""
        found = self._periods.get(dt)
        if found is None:
            amp, dac = self.config.amplifier, self.config.dac
            rig = period.Rig(
                gain=float(amp.gain),
                lsb=0.0 if dac is None else float(dac.lsb),
                v_max=float(amp.v_max),
                slew=float(amp.slew_rate * dt),
                dynamic=self._dynamic,
                breakdown_field=float(self.config.breakdown_field),
            )
            amp = replace(amp, bandwidth=self.amp_bandwidth)
            found = self._periods[dt] = (*self._decays(dt, amp, self.batch_shape), rig, tuple(rig))
        return found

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
        if not self._dynamic:  # an ideal amplifier is at the demand
            table, end = [tuple(0.0 for _ in row) for row in times], 0.0
        else:
            table, end = [tuple(float(amp.decay(t)) for t in row) for row in times], float(amp.decay(dt))
        return (np.array(table) if self._compiled else table), end

    @property
    def x(self):
        """True displacement of the mass, m."""
        return self._x

    def _displacement(self):
        x = model.displacement(self.state[0], self.membrane)
        return x if self.batch_shape else float(x)

    def step(self, command, dt: float) -> None:
        """Demand ``command`` volts from the amplifier, held for ``dt`` s (zero-order hold): the DAC
        quantises it and the amplifier limits it to ``[0, v_max]`` (:func:`period.drive`).

        A step that ends in a failure (field above ``breakdown_field``, Part B slack or a
        non-finite state) sets ``failure`` (``failure_code`` for a batch); a failed plant no
        longer moves, and a non-finite step is discarded, so the state is always finite.
        """
        if self.failure is not None:
            return
        self._dt = dt
        if self.disturbance is not None:
            self._disturb(self.elapsed * dt)
        self._step(command, dt)
        self.elapsed += 1

    def _disturb(self, t) -> None:
        """Apply the disturbance at the start of a period at time ``t`` (s since each reset): the
        load over the period and, once its time has come, the mass step."""
        d = self.disturbance
        if d.has_load:
            self._load = d.load(t) if self.batch_shape else float(d.load(t))
        if d.mass_step is None:
            return
        start, factor = d.mass_step
        if not self.batch_shape:
            if t >= start and not self._mass_stepped:
                self._set_mass(self.config.membrane.M * factor)
                self._mass_stepped = True
            return
        rows = np.flatnonzero((t >= start) & ~self._mass_stepped)
        if rows.size:
            self._set_mass(self._mass[rows] * factor, rows)
            self._mass_stepped[rows] = True

    @property
    def reading_offset(self):
        """The sensor's zero error now, m: :attr:`sensor_offset`, plus the disturbance's drift."""
        if self.disturbance is None or self.disturbance.offset_drift == 0.0:
            return self.sensor_offset
        return self.sensor_offset + self.disturbance.offset_drift * self.elapsed * self._dt

    def _step_one_compiled(self, command, dt: float) -> None:
        decays, end_decay, _, rig_values = self._period(dt)
        h = dt / self.config.substeps
        self._commit_one(
            *period.step_one(
                self.state, self.voltage, float(command), decays, end_decay, self.packed, rig_values, h, self._load
            )
        )

    def _step_one_python(self, command, dt: float) -> None:
        decays, end_decay, rig, _ = self._period(dt)
        h = dt / self.config.substeps
        self._commit_one(
            *period.one_period(
                self.state, self.voltage, float(command), decays, end_decay, self.membrane, rig, h, self._load
            )
        )

    def _commit_one(self, new: tuple, v: float, code: int) -> None:
        """Take one plant's new state ``new`` and output ``v`` where :func:`period.committed` says so
        for ``code``, record any failure, and move the sensor's delay line on (unless the plant
        holds still)."""
        self.failure_code, take = period.committed(self.failure_code, code)
        if self.failure_code:
            self.failure = FAILURES[self.failure_code - 1]
        if not take:
            return
        self.state, self.voltage = new, v
        self._x = self._past[self._head] = self._displacement()
        self._head = (self._head + 1) % len(self._past)

    def _batch_step(self, command: np.ndarray, x: np.ndarray, dt: float) -> period.BatchStep:
        """The :class:`period.BatchStep` of a period ``dt`` of this batch demanding ``command``,
        the new displacements going to ``x``."""
        decays, end_decay, _, rig_values = self._period(dt)
        return period.BatchStep(
            state=self.state,
            voltage=self.voltage,
            codes=self.failure_code,
            command=command,
            decays=decays,
            end_decay=end_decay,
            membranes=self.packed,
            rig=rig_values,
            h=dt / self.config.substeps,
            load=self._load,
            zeros=self._zeros,
            past=self._past,
            head=self._head,
            x=x,
            drives=self._drives,
            new=self._next,
        )

    def _step_batch_compiled(self, command, dt: float) -> None:
        n = self.batch_shape[0]
        x = self._x = np.empty(n)  # a new array: the last step's may still be read
        period.step_batch(self._batch_step(_members(command, n), x, dt))
        self._head = (self._head + 1) % len(self._past)

    def _step_batch_python(self, command, dt: float) -> None:
        decays, end_decay, rig, _ = self._period(dt)
        h = dt / self.config.substeps
        command = np.asarray(command, dtype=float)
        new, v, code = period.one_period(
            tuple(self.state), self.voltage, command, decays, end_decay, self.membrane, rig, h, self._load
        )
        codes, take = period.committed(self.failure_code, code)
        self.failure_code = codes.astype(np.int8)
        np.copyto(self.state, np.array(new), where=take)
        self.voltage = np.where(take, v, self.voltage)
        x = self._x = self._displacement()
        self._past[self._head] = x
        self._head = (self._head + 1) % len(self._past)

    def runs_compiled(self) -> bool:
        """Whether :meth:`run` takes one compiled loop: a batch, compiled, without a disturbance,
        too small to share out over threads."""
        return (
            self._compiled
            and len(self.batch_shape) == 1
            and self.disturbance is None
            and jit.batch_shares(self.batch_shape[0]) == 1
        )

    def run(self, commands, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`step` a batch once for each row of ``commands`` (V, shape ``(periods, batch)``);
        return its true displacements (m) and the amplifier's outputs (V) after each period, each of
        that shape. Where :meth:`runs_compiled`, in one compiled loop (:func:`period.run_batch`),
        with the numbers of the loop of steps."""
        commands = np.ascontiguousarray(commands, dtype=float)
        n = self.batch_shape[0] if len(self.batch_shape) == 1 else 0
        if commands.ndim != 2 or commands.shape[1] != n:
            raise ValueError(f"Plant.run: commands must have shape (periods, {n}); got {commands.shape}")
        xs, vs = np.empty_like(commands), np.empty_like(commands)
        if not self.runs_compiled() or not len(commands):
            for k, u in enumerate(commands):
                self.step(u, dt)
                xs[k], vs[k] = self.x, self.voltage
            return xs, vs
        self._dt = dt
        period.run_batch(self._batch_step(commands[0], xs[0], dt), commands, xs, vs)
        self._head = (self._head + len(commands)) % len(self._past)
        self.elapsed += len(commands)
        self._x = xs[-1].copy()
        return xs, vs

    @property
    def delayed(self):
        """The displacement that the sensor reads now, ``latency`` periods old, m."""
        return self._past[self._head]

    def measure(self):
        """One sensor reading of the displacement, m."""
        sensor = self.config.sensor
        return sensor_reading(
            self._past[self._head], self.rng, self.sensor_noise, sensor.resolution, self.reading_offset
        )

    def readings_at_rest(self, n: int, rng: np.random.Generator, rows: np.ndarray | None = None) -> np.ndarray:
        """What :func:`run_open_loop` of ``n`` periods at 0 V reads of this plant at rest (the
        membrane does not move there), with the noise drawn from ``rng``: shape ``(n,)``, or
        ``(n, len(rows))`` for the members ``rows`` of a batch. Call it on a plant at rest (just
        reset); the disturbance is left out, as the open-loop experiments leave it."""
        sensor = self.config.sensor
        if not self.batch_shape:
            return sensor_reading(np.full(n, self.x), rng, self.sensor_noise, sensor.resolution, self.sensor_offset)
        rows = np.arange(self.batch_shape[0]) if rows is None else np.asarray(rows)
        rest = np.broadcast_to(self.x[rows], (n, len(rows)))
        return sensor_reading(rest, rng, self.sensor_noise[rows], sensor.resolution, self.sensor_offset[rows])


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

    A failed plant (e.g. breakdown) holds its last state for the rest of the record. Where
    :meth:`Plant.runs_compiled` (one plant is run as a batch of one), the periods run in one
    compiled loop and the sensor reads the record afterwards, drawing its noise in the order a
    reading per period draws it: the numbers of the loop of steps and readings, which runs otherwise
    (and where a member failed: a failed plant's sensor holds its delay line, a batch's moves on).
    """
    rng = np.random.default_rng(rng) if isinstance(rng, int) else rng
    one = not config.batch_shape
    plant = Plant(config.batch(1) if one else config, rng=rng)
    if plant.runs_compiled() and len(voltages):
        rest = plant.x
        commands = np.asarray(voltages, dtype=float).reshape(len(voltages), -1)
        x, v = plant.run(np.broadcast_to(commands, (len(commands), plant.batch_shape[0])), dt)
        if not np.any(plant.failure_code):
            latency = config.sensor.latency
            delayed = np.concatenate([np.broadcast_to(rest, (latency, len(rest))), x])[: len(x)]
            x_meas = sensor_reading(delayed, rng, plant.sensor_noise, config.sensor.resolution, plant.sensor_offset)
            if one:
                x, x_meas, v = x[:, 0], x_meas[:, 0], v[:, 0]
            return Response(t=(np.arange(len(voltages)) + 1) * dt, x=x, x_meas=x_meas, voltage=v)
    plant = Plant(config, rng=rng)
    shape = (len(voltages), *plant.batch_shape)
    x, x_meas, v = np.empty(shape), np.empty(shape), np.empty(shape)
    for k, u in enumerate(voltages):
        plant.step(u, dt)
        x[k], x_meas[k], v[k] = plant.x, plant.measure(), plant.voltage
    return Response(t=(np.arange(len(voltages)) + 1) * dt, x=x, x_meas=x_meas, voltage=v)
