"""One fixed-step integrator, shared by every plant: classical Runge-Kutta 4 with substeps."""

from __future__ import annotations

from typing import Callable

State = tuple
"""A tuple of floats or of numpy arrays of one shape (a batch of plants)."""


def rk4(f: Callable[[State], State], state: State, dt: float, substeps: int) -> State:
    """Advance ``state' = f(state)`` by ``dt`` in ``substeps`` classical RK4 steps.

    The input (e.g. the voltage) is whatever ``f`` closes over, so it is held over ``dt``:
    the zero-order hold of a sampled controller.
    """
    h = dt / substeps
    half, sixth = 0.5 * h, h / 6.0  # hoisted: the same products as written out in each stage
    for _ in range(substeps):
        k1 = f(state)
        k2 = f(tuple([s + half * k for s, k in zip(state, k1)]))
        k3 = f(tuple([s + half * k for s, k in zip(state, k2)]))
        k4 = f(tuple([s + h * k for s, k in zip(state, k3)]))
        state = tuple([s + sixth * (a + 2.0 * b + 2.0 * c + d) for s, a, b, c, d in zip(state, k1, k2, k3, k4)])
    return state
