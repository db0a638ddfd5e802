"""One fixed-step integrator, shared by every plant: classical Runge-Kutta 4 with substeps, over
Eq. (1) driven by the amplifier's output.

:func:`advance` is plain Python over a list of floats (one plant) or arrays of shape
``(n_state, batch)`` (a batch); with numba installed, ``advance_one`` and ``advance_batch`` run the
same function compiled, over one plant's state array or every column of a batch.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from dea_gym.physics import model
from dea_gym.physics.jit import ENABLED, jitable, numba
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
def advance(state, v0, u, decays, p, h, k1, k2, k3, k4, tmp):
    """Advance ``state`` (see :func:`model.derivatives`) in place by one RK4 substep of length
    ``h`` per row of ``decays``; each row holds the amplifier's decay (see :func:`lagged`) at the
    substep's stage times (:func:`stage_times`), the output going from ``v0`` towards the demand
    ``u``. ``k1`` ... ``tmp`` are work buffers shaped like ``state``."""
    n = len(state)
    half = 0.5 * h
    sixth = h / 6.0
    for i in range(len(decays)):
        d = decays[i]
        v_mid = lagged(v0, u, d[1])
        model.derivatives(state, lagged(v0, u, d[0]), p, k1)
        for j in range(n):
            tmp[j] = state[j] + half * k1[j]
        model.derivatives(tmp, v_mid, p, k2)
        for j in range(n):
            tmp[j] = state[j] + half * k2[j]
        model.derivatives(tmp, v_mid, p, k3)
        for j in range(n):
            tmp[j] = state[j] + h * k3[j]
        model.derivatives(tmp, lagged(v0, u, d[2]), p, k4)
        for j in range(n):
            state[j] = state[j] + sixth * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])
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
    gent: bool
    gent_jm: float
    n_branches: int
    visco_mu: tuple
    visco_tau: tuple


_SCALARS = ("G", "mu", "eps", "H", "prestretch1", "prestretch2", "M", "c", "gent", "gent_jm")


def pack(p: MembraneParams, batch_shape: tuple[int, ...] = ()) -> np.ndarray:
    """The parameters as one float array for the compiled kernels: shape ``(n,)`` for one plant,
    ``(n, batch)`` for a batch: the fields of ``_SCALARS``, the number of branches, then the
    branches' moduli and times, each padded to ``MAX_COMPILED_BRANCHES``."""
    if p.n_branches > MAX_COMPILED_BRANCHES:
        raise ValueError(f"the compiled kernels take at most {MAX_COMPILED_BRANCHES} branches; got {p.n_branches}")
    pad = MAX_COMPILED_BRANCHES - p.n_branches
    values = [getattr(p, f) for f in _SCALARS] + [p.n_branches] + list(p.visco_mu) + [0.0] * pad + list(p.visco_tau) + [1.0] * pad
    return np.array([np.broadcast_to(np.asarray(v, dtype=float), batch_shape) for v in values])


@jitable
def _unpack(c) -> Constants:
    return Constants(
        c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7], c[8] != 0.0, c[9], int(c[10]),
        (c[11], c[12], c[13], c[14], c[15], c[16], c[17], c[18]),
        (c[19], c[20], c[21], c[22], c[23], c[24], c[25], c[26]),
    )


if ENABLED:

    @numba.njit(cache=False)
    def advance_one(state: np.ndarray, v0: float, u: float, decays: np.ndarray, constants: np.ndarray, h: float, work: np.ndarray) -> None:
        """:func:`advance` compiled, for one plant: ``state`` of shape ``(n,)``, ``decays``
        ``(substeps, 3)``, ``constants`` from :func:`pack`, ``work`` ``(5, n)``."""
        advance(state, v0, u, decays, _unpack(constants), h, work[0], work[1], work[2], work[3], work[4])

    @numba.njit(cache=False)
    def advance_batch(state: np.ndarray, v0: np.ndarray, u: np.ndarray, decays: np.ndarray, constants: np.ndarray, h: float) -> None:
        """:func:`advance` compiled, for every column of a batch: ``state`` of shape ``(n, batch)``,
        ``v0`` and ``u`` ``(batch,)``, ``decays`` ``(substeps, 3, batch)``. (One thread: numba's
        ``prange`` made the loop body slower than two threads gain, measured on 2 cores.)"""
        n_state, n = state.shape
        k1, k2, k3, k4, tmp, s = np.empty((6, n_state))  # one member's copies, contiguous
        d, p = np.empty(decays.shape[:2]), np.empty(constants.shape[0])
        for i in range(n):
            s[:], d[:], p[:] = state[:, i], decays[:, :, i], constants[:, i]
            advance(s, v0[i], u[i], d, _unpack(p), h, k1, k2, k3, k4, tmp)
            state[:, i] = s
