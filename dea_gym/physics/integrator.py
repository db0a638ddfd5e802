"""One fixed-step integrator, shared by every plant: classical Runge-Kutta 4 with substeps, over
Eq. (1) driven by the amplifier's output.

:func:`rk4_substep` is plain Python over a state tuple of floats (one plant) or of arrays (a
batch, numpy evaluating every member at once); :func:`advance` chains it over a control period.
With numba installed, ``advance_one`` runs the same functions compiled for one plant, and
``advance_batch`` for every member of a batch: there the loop over members is the innermost, each
member's state a tuple held in registers, so it vectorises (SIMD), and it is split over the cores.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from dea_gym.physics import model
from dea_gym.physics.jit import ENABLED, jitable, numba, replaced
from dea_gym.physics.params import MembraneParams


@jitable
def lagged(start, demand, decay):
    """The amplifier's output going from ``start`` towards ``demand``, once the gap has decayed by
    ``decay`` (1: still at ``start``; 0: at the demand, which is the input of an ideal amplifier)."""
    return demand + (start - demand) * decay


def stage_times(dt: float, substeps: int) -> list[tuple[float, float, float]]:
    """The times into a period of ``dt`` at which the RK4 stages of each substep read the input:
    ``(start, middle, end)``. Time advances by the same RK4 as the state, so these are its numbers."""
    h = dt / substeps
    half, sixth = 0.5 * h, h / 6.0
    times, t = [], 0.0
    for _ in range(substeps):
        times.append((t, t + half * 1.0, t + h * 1.0))
        t = t + sixth * (1.0 + 2.0 * 1.0 + 2.0 * 1.0 + 1.0)
    return times


@jitable
def _moved(state: tuple, a, rates: tuple) -> tuple:
    """``state + a * rates``, item by item."""
    out = state
    for j in range(len(state)):
        out = replaced(out, j, state[j] + a * rates[j])
    return out


@jitable(inline=True)
def rk4_substep(state: tuple, v_start, v_mid, v_end, p, h: float) -> tuple:
    """``state`` (see :func:`model.derivatives`) after one RK4 substep of length ``h``, the input
    being ``v_start``, ``v_mid`` and ``v_end`` at its start, middle and end."""
    k1 = model.derivatives(state, v_start, p)
    k2 = model.derivatives(_moved(state, 0.5 * h, k1), v_mid, p)
    k3 = model.derivatives(_moved(state, 0.5 * h, k2), v_mid, p)
    k4 = model.derivatives(_moved(state, h, k3), v_end, p)
    out = state
    sixth = h / 6.0
    for j in range(len(state)):
        out = replaced(out, j, state[j] + sixth * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j]))
    return out


@jitable
def advance(state: tuple, v0, u, decays, p, h: float) -> tuple:
    """``state`` after one RK4 substep of length ``h`` per row of ``decays``; each row holds the
    amplifier's decay (see :func:`lagged`) at the substep's stage times (:func:`stage_times`), the
    output going from ``v0`` towards the demand ``u``."""
    for i in range(len(decays)):
        d = decays[i]
        state = rk4_substep(state, lagged(v0, u, d[0]), lagged(v0, u, d[1]), lagged(v0, u, d[2]), p, h)
    return state


MAX_COMPILED_BRANCHES = 8
"""The compiled kernels take up to this many Maxwell branches (a plant with more runs in Python)."""


class Constants(NamedTuple):
    """What :func:`model.derivatives` reads of :class:`MembraneParams`, in the compiled kernels:
    plain numbers and fixed-length tuples, passed by value (no array to reference-count)."""

    G: float
    mu: float
    eps: float
    H: float
    prestretch1: float
    prestretch2: float
    M: float
    c: float
    gent_jm: float
    visco_mu: tuple
    visco_tau: tuple


_SCALARS = ("G", "mu", "eps", "H", "prestretch1", "prestretch2", "M", "c", "gent_jm")


def pack(p: MembraneParams, size: int = 1, rows: np.ndarray | None = None) -> np.ndarray:
    """The parameters of a plant (``size`` 1) or of a batch of ``size`` members (or of its members
    ``rows``) as one float array of shape ``(25, members)`` for the compiled kernels (which take a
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
        c[0, i], c[1, i], c[2, i], c[3, i], c[4, i], c[5, i], c[6, i], c[7, i], c[8, i],
        (c[9, i], c[10, i], c[11, i], c[12, i], c[13, i], c[14, i], c[15, i], c[16, i]),
        (c[17, i], c[18, i], c[19, i], c[20, i], c[21, i], c[22, i], c[23, i], c[24, i]),
    )


if ENABLED:

    @numba.njit(cache=False, error_model="numpy")
    def advance_one(
        state: tuple, v0: float, u: float, decays: np.ndarray, constants: np.ndarray, h: float, v_end: float, breakdown_field: float
    ) -> tuple[tuple, int]:
        """:func:`advance` compiled, for one plant (``state`` a tuple of floats, ``decays`` of shape
        ``(substeps, 3)``, ``constants`` from :func:`pack`), with the new state's
        :func:`model.failure_code` at the amplifier's output ``v_end``."""
        p = _unpack(constants, 0)
        new = advance(state, v0, u, decays, p, h)
        return new, model.failure_code(new[0], new[1], v_end, p, breakdown_field)

    @numba.njit(cache=False, error_model="numpy")
    def failure_codes(state: np.ndarray, voltage: np.ndarray, constants: np.ndarray, breakdown_field: float, out: np.ndarray) -> None:
        """:func:`model.failure_code` of every column of a batch's ``state``, into ``out``."""
        for i in range(np.uint64(state.shape[1])):
            out[i] = model.failure_code(state[0, i], state[1, i], voltage[i], _unpack(constants, i), breakdown_field)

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
                    x, lagged(a, b, decays[s, 0, i]), lagged(a, b, decays[s, 1, i]), lagged(a, b, decays[s, 2, i]), _unpack(constants, i), h
                )
                for j in range(len(zeros)):
                    state[j, i] = x[j]

    @numba.njit(cache=False, parallel=True)
    def advance_batch(state: np.ndarray, v0: np.ndarray, u: np.ndarray, decays: np.ndarray, constants: np.ndarray, h: float, zeros: tuple) -> None:
        """:func:`advance` compiled, for every column of a batch, in place: ``state`` of shape
        ``(n, batch)``, ``v0`` and ``u`` ``(batch,)``, ``decays`` ``(substeps, 3, batch)``,
        ``constants`` from :func:`pack`, ``zeros`` a tuple of ``n`` zeros (it fixes the state's
        length when compiling). The members are split into one contiguous share per thread."""
        n = state.shape[1]
        shares = numba.get_num_threads()
        for k in numba.prange(shares):
            _advance_members(state, v0, u, decays, constants, h, zeros, np.uint64(k * n // shares), np.uint64((k + 1) * n // shares))
