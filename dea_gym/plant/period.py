"""One control period of a plant, rig and membrane together, as :class:`dea_gym.plant.Plant` steps it.

:func:`one_period` is the period: the demanded voltage goes through the DAC and the amplifier
(:func:`drive`), RK4 integrates Eq. (1) over the period (:func:`dea_gym.physics.integrator.advance`)
and the failure check classifies the new state (:func:`dea_gym.physics.model.failure_code`);
:func:`committed` says whether the plant takes the new state. The sensor's delay line then takes
the new displacement (the sensor reads it with :func:`dea_gym.hardware.reading`). Python runs these
functions as they are, on floats or arrays of members. With numba installed, :func:`step_one` runs
them compiled for one plant and :func:`step_batch` for every member of a batch (a
:class:`BatchStep`), with the same numbers: there the loop over members is the innermost of each
part of the period (the RK4 substeps of :func:`one_period` outside it), each member's state a
tuple held in registers, so it vectorises (SIMD), and the members are split over the cores.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from dea_gym.hardware import quantized, slewed
from dea_gym.physics import model
from dea_gym.physics.integrator import advance, lagged, rk4_substep
from dea_gym.physics.jit import ENABLED, batch_shares, clip, jitable, kernel, numba, replaced, select
from dea_gym.physics.model import FailureCode
from dea_gym.physics.params import MembraneParams


class Rig(NamedTuple):
    """What one control period reads of the DAC, the amplifier and the breakdown limit, as numbers."""

    gain: float
    """The amplifier's gain, V/V."""
    lsb: float
    """The DAC's step, V at its output (0: no DAC)."""
    v_max: float
    """The amplifier's output limit, V."""
    slew: float
    """Largest change of the demand in one period, V (inf: unlimited)."""
    dynamic: bool
    """Whether the output lags the demand (an ideal amplifier is at it)."""
    breakdown_field: float
    """True field above which the membrane breaks down, V/m."""


@jitable
def drive(command, voltage, rig: Rig) -> tuple:
    """The amplifier's output at the start of a period and the demand it goes towards, for
    ``command`` volts demanded: quantised by the DAC at the amplifier's input, limited to
    ``[0, v_max]``, then moved at most ``rig.slew`` from the present output ``voltage``."""
    u = command
    if rig.lsb > 0.0:
        u = quantized(u / rig.gain, rig.lsb) * rig.gain
    u = clip(u, 0.0, rig.v_max)
    if rig.dynamic:
        return voltage, slewed(voltage, u, rig.slew)
    return u, u


@jitable
def one_period(state: tuple, voltage, command, decays, end_decay, p, rig: Rig, h, load) -> tuple:
    """One period of a plant (floats) or of the members of a batch (arrays, one entry per member):
    ``state`` the tuple ``(lam, lam_dot, q_1, ...)``, ``voltage`` the amplifier's output at its
    start, ``command`` the demand (V), ``decays`` the amplifier's lag at the RK4 stages (one row of
    3 per substep) and ``end_decay`` at the period's end, ``p`` the membrane (a
    :class:`~dea_gym.physics.params.MembraneParams` or :class:`MembraneNumbers`), ``h`` the substep (s),
    ``load`` the external force on the mass (N). Returns the new state, the output at the period's
    end and the new state's :class:`~dea_gym.physics.model.FailureCode`; :func:`committed` says
    whether the plant takes them."""
    v0, u = drive(command, voltage, rig)
    new = advance(state, v0, u, decays, p, h, load)
    v = lagged(v0, u, end_decay)
    return new, v, model.failure_code(new[0], new[1], v, p, rig.breakdown_field)


@jitable
def committed(code_before, code) -> tuple:
    """The failure code after a period and whether the plant takes the period's new state, for a
    plant with ``code_before`` before it and ``code`` from :func:`one_period` (numbers or arrays):
    a plant that had failed holds still and keeps its code; a non-finite step is discarded (the
    plant holds still, ``NUMERICAL`` recorded); otherwise it takes the new state, and any failure
    the state shows is recorded."""
    failed_before = code_before != FailureCode.NONE
    return select(failed_before, code_before, code), select(failed_before, False, code != FailureCode.NUMERICAL)


MAX_COMPILED_BRANCHES = 8
"""The compiled kernels take up to this many Maxwell branches (a plant with more runs in Python)."""


class MembraneNumbers(NamedTuple):
    """What the physics reads of :class:`MembraneParams`, as one period steps it: plain numbers (or
    arrays, one value per member of a batch) and tuples of the branches' moduli and times. The
    compiled kernels get them by value (no array to reference-count), their branches padded to
    :data:`MAX_COMPILED_BRANCHES`. The field order is the row order of :func:`pack`."""

    G: float
    mu: float
    eps: float
    H: float
    prestretch1: float
    prestretch2: float
    M: float
    c: float
    gent_jm: float
    L1: float
    visco_mu: tuple
    visco_tau: tuple

    @property
    def gent(self) -> bool:
        """Whether the Gent factor is on (:attr:`MembraneParams.gent`; the Python path reads it)."""
        return bool(np.any(np.isfinite(self.gent_jm)))

    @property
    def n_branches(self) -> int:
        """How many Maxwell branches (:attr:`MembraneParams.n_branches`)."""
        return len(self.visco_mu)


SCALARS = MembraneNumbers._fields[:-2]
"""The fields of :class:`MembraneNumbers` that hold one number: rows ``0 .. len(SCALARS) - 1`` of :func:`pack`;
the branches' moduli and then their times follow, :func:`branch_rows` rows each."""
_SCALAR_ZEROS = (0.0,) * len(SCALARS)
_BRANCH_ZEROS = (0.0,) * MAX_COMPILED_BRANCHES
_PADDING = {"visco_mu": 0.0, "visco_tau": 1.0}
"""What an unused branch row holds: no modulus, a time of 1 s (any positive time: nothing divides by 0)."""


def compilable(p: MembraneParams) -> bool:
    """Whether the compiled kernels take ``p``: a neo-Hookean membrane (see :func:`model.gent`) with
    at most :data:`MAX_COMPILED_BRANCHES` branches."""
    return p.n_branches <= MAX_COMPILED_BRANCHES and not p.gent


def branch_rows(p: MembraneParams) -> int:
    """Rows per branch field in :func:`pack`: :data:`MAX_COMPILED_BRANCHES`, or more for a membrane
    with more branches (which runs in Python)."""
    return max(MAX_COMPILED_BRANCHES, p.n_branches)


def pack(p: MembraneParams, size: int = 1) -> np.ndarray:
    """The parameters of a plant (``size`` 1) or of a batch of ``size`` members as one float array
    of shape ``(fields, members)``, in the order of :class:`MembraneNumbers`: a row per :data:`SCALARS`,
    then the branches' moduli and their times, each padded to :func:`branch_rows`."""
    pad = branch_rows(p) - p.n_branches
    values = [getattr(p, f) for f in SCALARS]
    for name in ("visco_mu", "visco_tau"):
        values += [*getattr(p, name), *[_PADDING[name]] * pad]
    packed = np.empty((len(values), size))
    for row, v in zip(packed, values, strict=True):
        row[:] = v  # a number or an array of one value per member, broadcast
    return packed


def membrane_views(packed: np.ndarray, n_branches: int) -> MembraneNumbers:
    """The :class:`MembraneNumbers` of a :func:`pack` array, each field a view of its rows (one value per
    member), with ``n_branches`` branches: what the Python path steps a batch with. The views see
    what is later written into ``packed``."""
    n, rows = len(SCALARS), (len(packed) - len(SCALARS)) // 2
    return MembraneNumbers(
        *packed[:n],
        visco_mu=tuple(packed[n : n + n_branches]),
        visco_tau=tuple(packed[n + rows : n + rows + n_branches]),
    )


@jitable
def _column(c, start, i, zeros: tuple) -> tuple:
    """Rows ``start .. start + len(zeros) - 1`` of column ``i`` of ``c``, as a tuple."""
    out = zeros
    for k in range(len(zeros)):
        out = replaced(out, k, c[start + k, i])
    return out


@jitable
def _member(c, i) -> MembraneNumbers:
    """Member ``i`` of an array from :func:`pack` (of a compilable membrane), for the compiled kernels."""
    n = len(_SCALAR_ZEROS)
    visco_mu = _column(c, n, i, _BRANCH_ZEROS)
    return MembraneNumbers(
        *_column(c, 0, i, _SCALAR_ZEROS), visco_mu, _column(c, n + len(_BRANCH_ZEROS), i, _BRANCH_ZEROS)
    )


class BatchStep(NamedTuple):
    """What one period of a batch reads and writes (:func:`step_batch`): arrays of one column per
    member, the rig and the state's length as plain tuples (numba types a named one much slower)."""

    state: np.ndarray
    """The members' states, ``(n, batch)``: updated."""
    voltage: np.ndarray
    """The amplifier's outputs, ``(batch,)``: updated."""
    codes: np.ndarray
    """The failure codes (:class:`~dea_gym.physics.model.FailureCode`), ``(batch,)``: updated."""
    command: np.ndarray
    """The demanded outputs, V, ``(batch,)``."""
    decays: np.ndarray
    """The amplifier's lag at the RK4 stages, ``(substeps, 3, batch)``."""
    end_decay: np.ndarray
    """The amplifier's lag at the period's end, ``(batch,)``."""
    membranes: np.ndarray
    """The membranes, from :func:`pack`."""
    rig: tuple
    """The values of a :class:`Rig`."""
    h: float
    """The RK4 substep, s."""
    load: np.ndarray
    """The external forces on the masses, N, ``(batch,)``."""
    zeros: tuple
    """A tuple of ``n`` zeros: it fixes the state's length when compiling."""
    past: np.ndarray
    """The sensor's delay line, one row per period: row ``head`` takes the new displacements."""
    head: int
    """The row of ``past`` that the period writes."""
    x: np.ndarray
    """Out: the new displacements, m, ``(batch,)``."""
    drives: np.ndarray
    """Scratch, ``(3, batch)``: each member's output at the start, demand and output at the end."""
    new: np.ndarray
    """Scratch, like ``state``: the period's new states."""


if ENABLED:

    @kernel(error_model="numpy")
    def step_one(
        state: tuple,
        voltage: float,
        command: float,
        decays: np.ndarray,
        end_decay: float,
        packed: np.ndarray,
        rig: tuple,
        h: float,
        load: float,
    ) -> tuple[tuple, float, int]:
        """:func:`one_period` of one plant, compiled (``state`` a tuple of floats, ``decays`` of
        shape ``(substeps, 3)``, ``packed`` from :func:`pack`, ``rig`` the values of a
        :class:`Rig` as a plain tuple: numba types a named one much slower)."""
        return one_period(state, voltage, command, decays, end_decay, _member(packed, 0), Rig(*rig), h, load)

    @kernel(error_model="numpy", nogil=True)
    def _drive_members(b: BatchStep, rig: Rig, lo, hi) -> None:
        for i in range(lo, hi):
            v0, u = drive(b.command[i], b.voltage[i], rig)
            b.drives[0, i], b.drives[1, i], b.drives[2, i] = v0, u, lagged(v0, u, b.end_decay[i])
            for j in range(b.state.shape[0]):
                b.new[j, i] = b.state[j, i]

    @kernel(error_model="numpy", nogil=True)
    def _advance_members(b: BatchStep, lo, hi) -> None:
        # lo and hi are unsigned, so the indices need no wrap-around of negative values: with that,
        # and each member's state a tuple, LLVM vectorises the loop over members.
        state, v0, u, decays, zeros = b.new, b.drives[0], b.drives[1], b.decays, b.zeros
        for s in range(decays.shape[0]):
            for i in range(lo, hi):
                x = zeros
                for j in range(len(zeros)):
                    x = replaced(x, j, state[j, i])
                a, c = v0[i], u[i]
                x = rk4_substep(
                    x,
                    lagged(a, c, decays[s, 0, i]),
                    lagged(a, c, decays[s, 1, i]),
                    lagged(a, c, decays[s, 2, i]),
                    _member(b.membranes, i),
                    b.h,
                    b.load[i],
                )
                for j in range(len(zeros)):
                    state[j, i] = x[j]

    @kernel(error_model="numpy", nogil=True)
    def _commit_members(b: BatchStep, rig: Rig, lo, hi) -> None:
        for i in range(lo, hi):
            p = _member(b.membranes, i)
            code = model.failure_code(b.new[0, i], b.new[1, i], b.drives[2, i], p, rig.breakdown_field)
            b.codes[i], take = committed(b.codes[i], code)
            if take:
                for j in range(b.state.shape[0]):
                    b.state[j, i] = b.new[j, i]
                b.voltage[i] = b.drives[2, i]
            b.x[i] = b.past[b.head, i] = model.displacement(b.state[0, i], p)

    @kernel(error_model="numpy", nogil=True)
    def _step_members(b: BatchStep, lo, hi) -> None:
        """:func:`one_period` of members ``lo`` to ``hi - 1`` of a batch, part by part (drive, the
        RK4 substeps, the failure check and :func:`committed`), each part a loop over the members."""
        rig = Rig(*b.rig)
        _drive_members(b, rig, lo, hi)
        _advance_members(b, lo, hi)
        _commit_members(b, rig, lo, hi)

    @kernel(parallel=True)
    def _step_shares(
        state, voltage, codes, command, decays, end_decay, membranes, rig, h, load, zeros, past, head, x, drives, new,
        shares,
    ) -> None:  # fmt: skip
        """:func:`_step_members` of every member, split into ``shares`` contiguous shares, one per
        thread (given, not asked of numba here: that would keep the kernel from numba's cache). It
        takes the fields of a :class:`BatchStep` one by one: numba's parallel loop refuses a tuple
        (the rig's) inside a tuple argument."""
        n = state.shape[1]
        for k in numba.prange(shares):
            b = BatchStep(
                state, voltage, codes, command, decays, end_decay, membranes, rig, h, load, zeros, past, head, x,
                drives, new,
            )  # fmt: skip
            _step_members(b, np.uint64(k * n // shares), np.uint64((k + 1) * n // shares))

    @kernel(error_model="numpy", nogil=True)
    def run_batch(b: BatchStep, commands: np.ndarray, xs: np.ndarray, vs: np.ndarray) -> None:
        """:func:`step_batch` for each row of ``commands`` (C-contiguous, ``(periods, batch)``) in
        one compiled loop on this thread (:func:`_step_members` of every member, one row a period),
        row ``k`` of ``xs`` and ``vs`` (the same shape) taking the displacements and amplifier
        outputs after period ``k``; ``b.x`` is not written. The same numbers as a loop of
        :func:`step_batch`."""
        n, head = np.uint64(b.state.shape[1]), b.head
        for k in range(commands.shape[0]):
            step = BatchStep(
                b.state, b.voltage, b.codes, commands[k], b.decays, b.end_decay, b.membranes, b.rig, b.h, b.load,
                b.zeros, b.past, head, xs[k], b.drives, b.new,
            )  # fmt: skip
            _step_members(step, np.uint64(0), n)
            vs[k] = b.voltage
            head = (head + 1) % b.past.shape[0]

    def step_batch(b: BatchStep) -> None:
        """One period of every member of a batch, in place: :func:`_step_shares` on
        :func:`~dea_gym.physics.jit.batch_shares` threads, or :func:`_step_members` on this one."""
        shares = batch_shares(b.state.shape[1])
        if shares > 1:
            _step_shares(*b, shares)
        else:
            _step_members(b, np.uint64(0), np.uint64(b.state.shape[1]))
