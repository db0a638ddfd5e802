"""One fixed-step integrator, shared by every plant: classical Runge-Kutta 4 with substeps, over
Eq. (1) driven by the amplifier's output.

:func:`rk4_substep` is plain Python over a state tuple of floats (one plant) or of arrays (a
batch, numpy evaluating every member at once); :func:`advance` chains it over a control period.
With numba installed, :mod:`dea_gym.plant.period` compiles the same functions.
"""

from __future__ import annotations

from dea_gym.physics import model
from dea_gym.physics.jit import jitable, replaced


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
        times.append((t, t + half, t + h))
        t = t + sixth * 6.0  # RK4 on dt/dt = 1: (h/6)(1 + 2 + 2 + 1), which need not round to h itself
    return times


@jitable
def _moved(state: tuple, a, rates: tuple) -> tuple:
    """``state + a * rates``, item by item."""
    out = state
    for j in range(len(state)):
        out = replaced(out, j, state[j] + a * rates[j])
    return out


@jitable(inline=True)
def rk4_substep(state: tuple, v_start, v_mid, v_end, p, h: float, load=0.0) -> tuple:
    """``state`` (see :func:`model.derivatives`) after one RK4 substep of length ``h``, the input
    being ``v_start``, ``v_mid`` and ``v_end`` at its start, middle and end, the external ``load``
    (N) held."""
    k1 = model.derivatives(state, v_start, p, load)
    k2 = model.derivatives(_moved(state, 0.5 * h, k1), v_mid, p, load)
    k3 = model.derivatives(_moved(state, 0.5 * h, k2), v_mid, p, load)
    k4 = model.derivatives(_moved(state, h, k3), v_end, p, load)
    out = state
    sixth = h / 6.0
    for j in range(len(state)):
        out = replaced(out, j, state[j] + sixth * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j]))
    return out


@jitable
def advance(state: tuple, v0, u, decays, p, h: float, load=0.0) -> tuple:
    """``state`` after one RK4 substep of length ``h`` per row of ``decays``; each row holds the
    amplifier's decay (see :func:`lagged`) at the substep's stage times (:func:`stage_times`), the
    output going from ``v0`` towards the demand ``u``."""
    for i in range(len(decays)):
        d = decays[i]
        state = rk4_substep(state, lagged(v0, u, d[0]), lagged(v0, u, d[1]), lagged(v0, u, d[2]), p, h, load)
    return state
