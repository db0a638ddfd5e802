"""The seeded training distribution of references: random triangles, sines, stairs, multisines, chirps.

Every draw is a fresh trajectory inside the paper's 0-110 um range, lasting ``TRAIN_DURATION`` s.
A draw that comes within 1 um everywhere of a paper task (which continuous draws practically never
do) is rejected and drawn again, so training never sees an evaluation trajectory.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from dea_gym.tasks.paper import PAPER_TASKS, UM
from dea_gym.tasks.trajectories import Chirp, Multisine, Sinusoid, Stair, Trajectory, Triangle

TRAIN_DURATION = 3.0
"""Length of a training episode, s."""

RANGE = (0.0, 110 * UM)
KINDS = ("triangle", "sinusoid", "stair", "multisine", "chirp")


def _span(rng: np.random.Generator, min_width: float = 10 * UM) -> tuple[float, float]:
    lo, hi = RANGE
    width = rng.uniform(min_width, hi - lo)
    low = rng.uniform(lo, hi - width)
    return low, low + width


def _draw(rng: np.random.Generator, kind: str) -> Trajectory:
    d = TRAIN_DURATION
    low, high = _span(rng)
    mean, half = 0.5 * (low + high), 0.5 * (high - low)
    if kind == "triangle":
        return Triangle(duration=d, low=low, high=high, period=float(rng.uniform(0.4, 6.0)))
    if kind == "sinusoid":
        frequency = float(np.exp(rng.uniform(np.log(0.2), np.log(12.0))))
        return Sinusoid(duration=d, mean=mean, amplitude=half, frequency=frequency)
    if kind == "stair":
        hold = float(rng.uniform(0.2, 1.0))
        n = int(np.ceil(d / hold))
        return Stair(levels=tuple(rng.uniform(*RANGE, size=n)), hold=hold)
    if kind == "multisine":
        k = int(rng.integers(2, 5))
        amps = rng.dirichlet(np.ones(k)) * half
        freqs = np.exp(rng.uniform(np.log(0.2), np.log(12.0), size=k))
        phases = rng.uniform(0, 2 * np.pi, size=k)
        floats = lambda values: tuple(float(v) for v in values)  # noqa: E731  (checked faster than numpy scalars)
        return Multisine(
            duration=d, mean=mean, amplitudes=floats(amps), frequencies=floats(freqs), phases=floats(phases)
        )
    if kind == "chirp":
        f0 = float(rng.uniform(0.1, 2.0))
        return Chirp(duration=d, mean=mean, amplitude=half, f0=f0, f1=float(rng.uniform(f0, 15.0)))
    raise ValueError(f"kind must be one of {KINDS}; got {kind!r}")


COARSE = 50
""":func:`_matches_paper_task` compares every ``COARSE``-th sample first."""


@lru_cache(maxsize=8)
def _paper_grid(dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Sample times from 0 by ``dt`` over the longest training draw, and the paper tasks on them,
    shape ``(n_tasks, n)``: a draw of duration ``d`` is compared on the prefix ``arange(0, d, dt)``."""
    t = np.arange(0.0, TRAIN_DURATION + 1.0, dt)  # a stair can last up to one hold (<= 1 s) longer
    return t, np.array([task.position(t) for task in PAPER_TASKS.values()])


def _matches_paper_task(traj: Trajectory, dt: float = 1e-3, tol: float = 1 * UM) -> bool:
    t, paper = _paper_grid(dt)
    n = math.ceil(traj.duration / dt)  # the length of arange(0, duration, dt)
    if n > len(t):
        raise ValueError(f"a training draw of {traj.duration} s is longer than the paper grid of {t[-1]:.3f} s")
    t, paper = t[:n], paper[:, :n]
    # A match needs every sample within tol: one sample of a coarse subset beyond it rules a task out.
    coarse = np.max(np.abs(traj.position(t[::COARSE]) - paper[:, ::COARSE]), axis=1) < tol
    if not np.any(coarse):
        return False
    return bool(np.any(np.max(np.abs(traj.position(t) - paper[coarse]), axis=1) < tol))


def sample_training_task(rng: np.random.Generator) -> Trajectory:
    """One training reference drawn from ``rng`` (a kind uniformly, then its parameters)."""
    while True:
        traj = _draw(rng, KINDS[int(rng.integers(len(KINDS)))])
        if not _matches_paper_task(traj):
            return traj
