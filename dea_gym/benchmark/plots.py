"""Per-task plots in the manner of the paper's Figs. 3-5: the reference and the best agents'
displacement, their tracking error and their voltage on the calibrated plant (µm and kV here,
at the edge; the traces are SI)."""

from __future__ import annotations

import io
from collections.abc import Callable, Mapping
from pathlib import Path

import numpy as np

from dea_gym.benchmark.leaderboard import REFERENCE_AGENT, Leaderboard
from dea_gym.benchmark.store import atomic_write

TOP_AGENTS = 3
"""Agents plotted per task (the best by mean e_rms), plus the paper's feedforward."""


def plotted_agents(board: Leaderboard, task: str, top: int = TOP_AGENTS) -> dict[str, str]:
    """The ``top`` agents on ``task`` by mean e_rms, then the feedforward if it is not among them,
    each with its legend label (name and e_rms on the calibrated plant)."""
    results = board.results
    best = sorted(results, key=lambda a: results[a][task]["e_rms_mean"])[:top]
    if REFERENCE_AGENT in results and REFERENCE_AGENT not in best:
        best.append(REFERENCE_AGENT)
    return {a: f"{a} (e_rms {results[a][task]['e_rms_calibrated']:.3g} µm)" for a in best}


def plot_task(task: str, labels: Mapping[str, str], traces: Callable[[str], dict[str, np.ndarray]], path: Path) -> None:
    """Write ``path`` (PNG): displacement, error and voltage on ``task`` of the agents ``labels``
    maps to their legend labels.

    ``traces(agent)`` gives the agent's calibrated-plant trace ``t, x_ref, x, voltage`` (SI).
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7.0, 6.0), dpi=110)
    FigureCanvasAgg(fig)
    ax_x, ax_e, ax_v = fig.subplots(3, 1, sharex=True)
    first = traces(next(iter(labels)))
    ax_x.plot(first["t"], first["x_ref"] * 1e6, "k--", lw=1.2, label="reference")
    for rank, (agent, label) in enumerate(labels.items()):
        tr = traces(agent)
        z = len(labels) - rank  # the best agent drawn on top
        ax_x.plot(tr["t"], tr["x"] * 1e6, lw=0.9, label=label, zorder=z)
        ax_e.plot(tr["t"], (tr["x"] - tr["x_ref"]) * 1e6, lw=0.8, zorder=z)
        ax_v.plot(tr["t"], tr["voltage"] * 1e-3, lw=0.8, zorder=z)
    ax_x.set_ylabel("displacement (µm)")
    ax_e.set_ylabel("error (µm)")
    ax_v.set_ylabel("voltage (kV)")
    ax_v.set_xlabel("time (s)")
    ax_x.set_title(f"{task}: calibrated plant")
    ax_x.legend(loc="upper right", fontsize=7, ncol=2)
    for ax in (ax_x, ax_e, ax_v):
        ax.grid(alpha=0.3)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    atomic_write(path, buf.getvalue())


def plot_performance_profile(board: Leaderboard, path: Path) -> None:
    """Write ``path`` (PNG): the ranking's performance profiles (:attr:`Leaderboard.performance_profile`),
    drawn by rliable (``rliable.plot_utils.plot_performance_profiles``) on a log scale of tau."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from rliable import plot_utils

    profile = board.performance_profile
    taus = np.array(profile["taus"])
    curves = {agent: np.array(fraction) for agent, fraction in profile["fraction"].items()}
    fig = Figure(figsize=(7.5, 4.5), dpi=110)
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    plot_utils.plot_performance_profiles(
        curves,
        taus,
        ax=ax,
        xlabel=rf"$\tau$: e_rms over the {REFERENCE_AGENT}'s on the same cell",
        ylabel=r"share of episodes with ratio $\leq \tau$",
        linestyles={a: "dashed" if a == REFERENCE_AGENT else "solid" for a in curves},
        color_palette="tab20",  # a colour per row of the ranking (seaborn's default repeats after 10)
    )
    ax.set_xscale("log")
    ax.axvline(1.0, color="k", lw=0.8, alpha=0.5)
    ax.legend(list(curves), fontsize=6, ncol=2, loc="lower right")
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    atomic_write(path, buf.getvalue())
