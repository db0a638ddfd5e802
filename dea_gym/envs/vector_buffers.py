"""What the vector env holds ahead for its sub-envs: their references (:class:`ReferenceWindows`)
and their sensor noise (:class:`NoiseBuffer`), each a ``(periods, num_envs)`` array with a column
per sub-env, so that a step reads one row of all of them."""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import numpy as np

from dea_gym.envs.dea_actuator import reference_layout, reference_window
from dea_gym.tasks import Trajectory
from dea_gym.tasks.trajectories import stack, stack_key

FILL_BLOCK = 256
"""Sub-envs whose references are evaluated in one stacked call (a block's arrays stay in cache)."""
FILL_THREADS = min(4, os.cpu_count() or 1)
"""Threads that evaluate the blocks of a refill of many windows (each block writes its own rows,
so the result does not depend on their number or order; a pool lives for one refill only)."""
COPY_BLOCK = 64
"""Columns that :func:`put_columns` copies at a time."""


class ReferenceWindows:
    """Each sub-env's references (m) over the next ``chunk`` control periods.

    Column ``i`` of :attr:`window` is sub-env ``i``'s :func:`reference_window`, whose period
    ``phase - lag[i]`` is the current one. Every window is refilled together when the shared
    :attr:`phase` reaches ``chunk``, so a step reads the same rows of all of them; a sub-env that
    begins an episode fills its own from the current phase on, and one that failed and holds still
    falls behind the phase (its :attr:`lag`). Sub-envs whose trajectories are of one kind and shape
    are evaluated together (:func:`dea_gym.tasks.trajectories.stack`, same numbers).
    """

    def __init__(self, n: int, chunk: int, dt: float) -> None:
        self.chunk, self.dt = chunk, dt
        self.layout = reference_layout(dt)
        """``(stride, columns)``: where a period's references lie in a window."""
        stride, columns = self.layout
        self.window = np.zeros((chunk * stride if stride > 1 else chunk + columns[-1], n))
        self.phase = chunk  # the first refill fills every window
        self.lag = np.zeros(n, dtype=np.int64)
        """Periods that a failed sub-env (which holds still) has fallen behind the phase."""
        self.keys: list[tuple | None] = [None] * n
        """Each sub-env's :func:`stack_key`: which trajectories are evaluated together."""

    def begin(self, i: int, task: Trajectory) -> None:
        """Sub-env ``i`` begins an episode on ``task`` (its window is filled by :meth:`fill`)."""
        self.keys[i] = stack_key(task)
        self.lag[i] = 0

    def fill(self, rows: np.ndarray, phase: int, tasks: Sequence[Trajectory], periods: np.ndarray) -> None:
        """Write the references of sub-envs ``rows`` (each on ``tasks[i]`` at its period
        ``periods[i]``) into their windows, from period ``phase`` of the window to its end."""
        groups: dict[tuple | None, list[int]] = {}
        for j, i in enumerate(rows):
            groups.setdefault(self.keys[i], []).append(j)
        n = self.chunk - phase
        windows = np.empty((len(rows), self.window.shape[0] - phase * self.layout[0]))  # one row per sub-env
        blocks = []
        for key, members in groups.items():
            if key is None:  # not stackable: one by one
                blocks += [[j] for j in members]
            else:
                blocks += [members[b : b + FILL_BLOCK] for b in range(0, len(members), FILL_BLOCK)]

        def evaluate(block: list[int]) -> None:
            if len(block) == 1:
                j = block[0]
                windows[j] = reference_window(tasks[rows[j]], int(periods[rows[j]]), n, self.dt)
            else:
                stacked = stack([tasks[rows[j]] for j in block])
                windows[block] = reference_window(stacked, periods[rows[block]][:, None], n, self.dt)

        in_threads(evaluate, blocks, len(rows) >= FILL_BLOCK)
        put_columns(self.window, phase * self.layout[0], rows, windows)


class NoiseBuffer:
    """Each sub-env's sensor noise: standard normals from its own generator, drawn ahead for its
    measurements, and the generator put back where the scalar env's would be when an episode ends
    before it used them all.

    Column ``i`` of :attr:`normals` holds sub-env ``i``'s, from row :attr:`start` ``[i]`` on, of which
    it used :attr:`used` ``[i]``. Without noise (``noisy`` false) nothing is drawn.
    """

    def __init__(self, n: int, chunk: int, noisy: bool) -> None:
        self.chunk, self.noisy = chunk, noisy
        self.normals = np.zeros((chunk if noisy else 1, n))
        self.start = np.zeros(n, dtype=np.int64)
        self.used = np.zeros(n, dtype=np.int64)
        self.length = np.zeros(n, dtype=np.int64)
        self._state: list[dict | None] = [None] * n

    def begin(self, i: int) -> None:
        """Sub-env ``i`` begins an episode (its noise is drawn by :meth:`draw`)."""
        self.used[i] = self.length[i] = 0

    def rewind(self, i: int, rng: np.random.Generator) -> None:
        """Put sub-env ``i``'s generator back where the scalar env's would be: the noise drawn ahead
        of an episode that ended early was never used by it."""
        if self.used[i] < self.length[i]:
            rng.bit_generator.state = self._state[i]
            rng.standard_normal(int(self.used[i]))

    def draw(self, rows: np.ndarray, phase: int, rngs: Sequence[np.random.Generator], remaining: np.ndarray) -> None:
        """Draw the noise of sub-envs ``rows`` from row ``phase`` to the end of the buffer, or for
        the ``remaining`` measurements of their episodes (one per sub-env of ``rows``) if fewer."""
        if not self.noisy or not rows.size:
            return
        lengths = np.minimum(np.maximum(remaining, 1), self.chunk - phase)
        drawn = np.empty((len(rows), self.chunk - phase))  # one row per sub-env
        for j, (i, n) in enumerate(zip(rows.tolist(), lengths.tolist(), strict=True)):
            rng = rngs[i]
            self._state[i] = rng.bit_generator.state
            rng.standard_normal(out=drawn[j, :n])
        put_columns(self.normals, phase, rows, drawn)
        self.start[rows], self.used[rows], self.length[rows] = phase, 0, lengths


def in_threads(work: Callable[[Any], None], parts: Sequence[Any], large: bool) -> None:
    """``work`` of every part, on ``FILL_THREADS`` threads when the work is ``large`` and in several
    parts (numpy lets go of the GIL on large arrays; each part writes its own rows, so the result
    does not depend on the order). A pool lives for one call only: starting it costs about as much
    as filling a few windows, so the few sub-envs that begin an episode at a step fill theirs here."""
    if large and len(parts) > 1 and FILL_THREADS > 1:
        with ThreadPoolExecutor(FILL_THREADS) as pool:
            list(pool.map(work, parts))
    else:
        for part in parts:
            work(part)


def put_columns(target: np.ndarray, start: int, rows: np.ndarray, values: np.ndarray) -> None:
    """``target[start:, rows] = values.T``; when ``rows`` are all the columns, a few at a time (a
    transposed copy that stays in cache: twice as fast)."""
    if len(rows) < target.shape[1]:
        target[start:, rows] = values.T
        return
    for b in range(0, len(rows), COPY_BLOCK):
        target[start:, b : b + COPY_BLOCK] = values[b : b + COPY_BLOCK].T
