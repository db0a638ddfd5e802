"""One control period of a plant, rig and membrane together, as :class:`dea_gym.plant.Plant` steps it.

The demanded voltage goes through the DAC and the amplifier (:func:`drive`), RK4 integrates Eq. (1)
over the period (:func:`dea_gym.physics.integrator.advance`), the failure check classifies the new
state (:func:`dea_gym.physics.model.failure_code`) and the sensor's delay line takes the new
displacement (the sensor reads it with :func:`dea_gym.hardware.reading`). Python runs these
functions as they are, on floats or arrays. With numba installed, :func:`step_one` runs them
compiled for one plant and :func:`step_batch` for every member of a batch, with the same numbers:
there the loop over members is the innermost, each member's state a tuple held in registers, so
it vectorises (SIMD), and the members are split over the cores.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from dea_gym.hardware import quantized, slewed
from dea_gym.physics import model
from dea_gym.physics.integrator import advance, lagged, rk4_substep
from dea_gym.physics.jit import ENABLED, batch_shares, clip, jitable, kernel, numba, replaced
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


MAX_COMPILED_BRANCHES = 8
"""The compiled kernels take up to this many Maxwell branches (a plant with more runs in Python)."""


class Constants(NamedTuple):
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


SCALARS = Constants._fields[:-2]
"""The fields of :class:`Constants` that hold one number: rows ``0 .. len(SCALARS) - 1`` of :func:`pack`;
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
    of shape ``(fields, members)``, in the order of :class:`Constants`: a row per :data:`SCALARS`,
    then the branches' moduli and their times, each padded to :func:`branch_rows`."""
    pad = branch_rows(p) - p.n_branches
    values = [getattr(p, f) for f in SCALARS]
    for name in ("visco_mu", "visco_tau"):
        values += [*getattr(p, name), *[_PADDING[name]] * pad]
    packed = np.empty((len(values), size))
    for row, v in zip(packed, values, strict=True):
        row[:] = v  # a number or an array of one value per member, broadcast
    return packed


def unpacked(packed: np.ndarray, n_branches: int) -> Constants:
    """The :class:`Constants` of a :func:`pack` array, each field a view of its rows (one value per
    member), with ``n_branches`` branches: what the Python path steps a batch with. The views see
    what is later written into ``packed``."""
    n, rows = len(SCALARS), (len(packed) - len(SCALARS)) // 2
    return Constants(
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
def _unpack(c, i) -> Constants:
    """Member ``i`` of an array from :func:`pack` (of a compilable membrane), for the compiled kernels."""
    n = len(_SCALAR_ZEROS)
    visco_mu = _column(c, n, i, _BRANCH_ZEROS)
    return Constants(*_column(c, 0, i, _SCALAR_ZEROS), visco_mu, _column(c, n + len(_BRANCH_ZEROS), i, _BRANCH_ZEROS))


if ENABLED:

    @kernel(error_model="numpy")
    def step_one(
        state: tuple,
        voltage: float,
        command: float,
        decays: np.ndarray,
        end_decay: float,
        constants: np.ndarray,
        rig: tuple,
        h: float,
        load: float,
    ) -> tuple[tuple, float, int]:
        """One period of one plant (``state`` a tuple of floats, ``voltage`` the amplifier's output,
        ``decays`` of shape ``(substeps, 3)``, ``constants`` from :func:`pack`, ``rig`` the values of
        a :class:`Rig` as a plain tuple: numba types a named one much slower, ``load`` the external
        force on the mass, N): the new state, the output at the period's end and the new state's
        :func:`model.failure_code`."""
        rig = Rig(*rig)
        p = _unpack(constants, 0)
        v0, u = drive(command, voltage, rig)
        new = advance(state, v0, u, decays, p, h, load)
        v = lagged(v0, u, end_decay)
        return new, v, model.failure_code(new[0], new[1], v, p, rig.breakdown_field)

    @kernel(error_model="numpy", nogil=True)
    def _drive_members(state, new, voltage, command, end_decay, rig, drives, lo, hi) -> None:
        for i in range(lo, hi):
            v0, u = drive(command[i], voltage[i], rig)
            drives[0, i], drives[1, i], drives[2, i] = v0, u, lagged(v0, u, end_decay[i])
            for j in range(state.shape[0]):
                new[j, i] = state[j, i]

    @kernel(error_model="numpy", nogil=True)
    def _advance_members(state, v0, u, decays, constants, h, load, zeros, lo, hi) -> None:
        # lo and hi are unsigned, so the indices need no wrap-around of negative values: with that,
        # and each member's state a tuple, LLVM vectorises the loop over members.
        for s in range(decays.shape[0]):
            for i in range(lo, hi):
                x = zeros
                for j in range(len(zeros)):
                    x = replaced(x, j, state[j, i])
                a, b = v0[i], u[i]
                x = rk4_substep(
                    x,
                    lagged(a, b, decays[s, 0, i]),
                    lagged(a, b, decays[s, 1, i]),
                    lagged(a, b, decays[s, 2, i]),
                    _unpack(constants, i),
                    h,
                    load[i],
                )
                for j in range(len(zeros)):
                    state[j, i] = x[j]

    @kernel(error_model="numpy", nogil=True)
    def _commit_members(state, new, voltage, codes, drives, constants, rig, past, head, x, lo, hi) -> None:
        for i in range(lo, hi):
            p = _unpack(constants, i)
            if codes[i] == 0:  # a failed member holds still
                codes[i] = model.failure_code(new[0, i], new[1, i], drives[2, i], p, rig.breakdown_field)
                if codes[i] != 3:  # a non-finite step is discarded
                    for j in range(state.shape[0]):
                        state[j, i] = new[j, i]
                    voltage[i] = drives[2, i]
            x[i] = past[head, i] = model.displacement(state[0, i], p)

    @kernel(parallel=True)
    def _step_shares(
        state,
        voltage,
        codes,
        command,
        decays,
        end_decay,
        constants,
        rig,
        h,
        load,
        zeros,
        past,
        head,
        x,
        drives,
        new,
        shares,
    ) -> None:
        """One period of every member of a batch, in place: ``state`` of shape ``(n, batch)``,
        ``voltage`` (the amplifier's outputs), ``codes`` (failure codes: a member that failed
        holds still), ``command`` ``(batch,)``, ``decays`` ``(substeps, 3, batch)``, ``end_decay``
        ``(batch,)``, ``constants`` from :func:`pack`, ``rig`` as for :func:`step_one`, ``load``
        ``(batch,)`` the external forces on the masses (N), ``zeros`` a
        tuple of ``n`` zeros (it fixes the state's length when compiling). The new displacements go
        into ``x`` and row ``head`` of the sensor's delay line ``past``; ``drives`` ``(3, batch)`` and
        ``new`` (like ``state``) are scratch. The members are split into ``shares`` contiguous
        shares, one per thread (given, not asked of numba here: that would keep the kernel from
        numba's cache)."""
        n = state.shape[1]
        for k in numba.prange(shares):
            lo, hi = np.uint64(k * n // shares), np.uint64((k + 1) * n // shares)
            _step_members(
                state, voltage, codes, command, decays, end_decay, constants, rig, h, load, zeros, past, head, x,
                drives, new, lo, hi,
            )  # fmt: skip

    @kernel(error_model="numpy", nogil=True)
    def _step_members(
        state, voltage, codes, command, decays, end_decay, constants, rig, h, load, zeros, past, head, x, drives, new,
        lo, hi,
    ) -> None:  # fmt: skip
        """One period of members ``lo`` to ``hi - 1`` of a batch (:func:`_step_shares`' arguments)."""
        rig = Rig(*rig)
        _drive_members(state, new, voltage, command, end_decay, rig, drives, lo, hi)
        _advance_members(new, drives[0], drives[1], decays, constants, h, load, zeros, lo, hi)
        _commit_members(state, new, voltage, codes, drives, constants, rig, past, head, x, lo, hi)

    def step_batch(
        state, voltage, codes, command, decays, end_decay, constants, rig, h, load, zeros, past, head, x, drives, new
    ) -> None:
        """One period of every member of a batch, in place: :func:`_step_shares` on
        :func:`~dea_gym.physics.jit.batch_shares` threads, or :func:`_step_members` on this one."""
        args = (
            state,
            voltage,
            codes,
            command,
            decays,
            end_decay,
            constants,
            rig,
            h,
            load,
            zeros,
            past,
            head,
            x,
            drives,
        )
        shares = batch_shares(state.shape[1])
        if shares > 1:
            _step_shares(*args, new, shares)
        else:
            _step_members(*args, new, np.uint64(0), np.uint64(state.shape[1]))
