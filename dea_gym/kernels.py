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
from dea_gym.physics.jit import ENABLED, clip, jitable, numba, replaced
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
    """What the physics reads of :class:`MembraneParams`, in the compiled kernels: plain numbers and
    fixed-length tuples, passed by value (no array to reference-count)."""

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


_SCALARS = ("G", "mu", "eps", "H", "prestretch1", "prestretch2", "M", "c", "gent_jm", "L1")


def pack(p: MembraneParams, size: int = 1, rows: np.ndarray | None = None) -> np.ndarray:
    """The parameters of a plant (``size`` 1) or of a batch of ``size`` members (or of its members
    ``rows``) as one float array of shape ``(26, members)`` for the compiled kernels (which take a
    neo-Hookean membrane: see :func:`model.gent`): the fields of ``_SCALARS``, then the branches'
    moduli and times, each padded to ``MAX_COMPILED_BRANCHES`` (the state's length says how many
    are real)."""
    if p.n_branches > MAX_COMPILED_BRANCHES:
        raise ValueError(f"the compiled kernels take at most {MAX_COMPILED_BRANCHES} branches; got {p.n_branches}")
    if p.gent:
        raise ValueError("the compiled kernels take a neo-Hookean membrane (gent_jm = inf); a Gent one runs in Python")
    pad = MAX_COMPILED_BRANCHES - p.n_branches
    values = [getattr(p, f) for f in _SCALARS] + list(p.visco_mu) + [0.0] * pad + list(p.visco_tau) + [1.0] * pad
    if rows is None:
        return np.array([np.broadcast_to(np.asarray(v, dtype=float), (size,)) for v in values])
    return np.array([v[rows] if type(v) is np.ndarray else np.full(len(rows), float(v)) for v in values])


@jitable
def _unpack(c, i) -> Constants:
    """Member ``i`` of an array from :func:`pack`."""
    return Constants(
        c[0, i],
        c[1, i],
        c[2, i],
        c[3, i],
        c[4, i],
        c[5, i],
        c[6, i],
        c[7, i],
        c[8, i],
        c[9, i],
        (c[10, i], c[11, i], c[12, i], c[13, i], c[14, i], c[15, i], c[16, i], c[17, i]),
        (c[18, i], c[19, i], c[20, i], c[21, i], c[22, i], c[23, i], c[24, i], c[25, i]),
    )


if ENABLED:

    @numba.njit(cache=False, error_model="numpy")
    def step_one(
        state: tuple,
        voltage: float,
        command: float,
        decays: np.ndarray,
        end_decay: float,
        constants: np.ndarray,
        rig: tuple,
        h: float,
    ) -> tuple[tuple, float, int]:
        """One period of one plant (``state`` a tuple of floats, ``voltage`` the amplifier's output,
        ``decays`` of shape ``(substeps, 3)``, ``constants`` from :func:`pack`, ``rig`` the values of
        a :class:`Rig` as a plain tuple: numba types a named one much slower): the new state, the
        output at the period's end and the new state's :func:`model.failure_code`."""
        rig = Rig(*rig)
        p = _unpack(constants, 0)
        v0, u = drive(command, voltage, rig)
        new = advance(state, v0, u, decays, p, h)
        v = lagged(v0, u, end_decay)
        return new, v, model.failure_code(new[0], new[1], v, p, rig.breakdown_field)

    @numba.njit(cache=False, error_model="numpy", nogil=True)
    def _drive_members(state, new, voltage, command, end_decay, rig, drives, lo, hi) -> None:
        for i in range(lo, hi):
            v0, u = drive(command[i], voltage[i], rig)
            drives[0, i], drives[1, i], drives[2, i] = v0, u, lagged(v0, u, end_decay[i])
            for j in range(state.shape[0]):
                new[j, i] = state[j, i]

    @numba.njit(cache=False, error_model="numpy", nogil=True)
    def _advance_members(state, v0, u, decays, constants, h, zeros, lo, hi) -> None:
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
                )
                for j in range(len(zeros)):
                    state[j, i] = x[j]

    @numba.njit(cache=False, error_model="numpy", nogil=True)
    def _settle_members(state, new, voltage, codes, drives, constants, rig, past, head, x, lo, hi) -> None:
        for i in range(lo, hi):
            p = _unpack(constants, i)
            if codes[i] == 0:  # a failed member holds still
                codes[i] = model.failure_code(new[0, i], new[1, i], drives[2, i], p, rig.breakdown_field)
                if codes[i] != 3:  # a non-finite step is discarded
                    for j in range(state.shape[0]):
                        state[j, i] = new[j, i]
                    voltage[i] = drives[2, i]
            x[i] = past[head, i] = model.displacement(state[0, i], p)

    @numba.njit(cache=False, parallel=True)
    def step_batch(
        state, voltage, codes, command, decays, end_decay, constants, rig, h, zeros, past, head, x, drives, new
    ) -> None:
        """One period of every member of a batch, in place: ``state`` of shape ``(n, batch)``,
        ``voltage`` (the amplifier's outputs), ``codes`` (failure codes: a member that failed
        holds still), ``command`` ``(batch,)``, ``decays`` ``(substeps, 3, batch)``, ``end_decay``
        ``(batch,)``, ``constants`` from :func:`pack`, ``rig`` as for :func:`step_one`, ``zeros`` a
        tuple of ``n`` zeros (it fixes the state's length when compiling). The new displacements go
        into ``x`` and row ``head`` of the sensor's delay line ``past``; ``drives`` ``(3, batch)`` and
        ``new`` (like ``state``) are scratch. The members are split into one contiguous share per
        thread."""
        rig = Rig(*rig)
        n = state.shape[1]
        shares = numba.get_num_threads()
        for k in numba.prange(shares):
            lo, hi = np.uint64(k * n // shares), np.uint64((k + 1) * n // shares)
            _drive_members(state, new, voltage, command, end_decay, rig, drives, lo, hi)
            _advance_members(new, drives[0], drives[1], decays, constants, h, zeros, lo, hi)
            _settle_members(state, new, voltage, codes, drives, constants, rig, past, head, x, lo, hi)
