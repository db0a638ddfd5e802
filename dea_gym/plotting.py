"""Matplotlib figures: the env's live plot and ``dea-gym evaluate --plot`` (µm and kV at the edge, SI inside)."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from dea_gym.evaluation import Episode

UM = 1e-6


def render_history(history: np.ndarray, fig=None, show: bool = False):
    """Plot rows ``(t s, x_ref m, x m, voltage V)``; return ``(rgb uint8 array, figure)``."""
    import matplotlib

    if not show:
        matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    if fig is None:
        fig, _ = plt.subplots(2, 1, figsize=(6, 4), sharex=True, dpi=80)
        if show:
            plt.ion()
            fig.show()
    ax_x, ax_v = fig.axes
    ax_x.clear()
    ax_v.clear()
    if len(history):
        t, ref, x, v = history.T
        ax_x.plot(t, ref * 1e6, "b--", label="reference")
        ax_x.plot(t, x * 1e6, "k-", label="displacement")
        ax_v.plot(t, v * 1e-3, "r-")
    ax_x.set_ylabel("x (µm)")
    ax_x.legend(loc="upper right", fontsize=8)
    ax_v.set_ylabel("Φ (kV)")
    ax_v.set_xlabel("t (s)")
    fig.tight_layout()
    fig.canvas.draw()
    frame = np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()
    if show:
        fig.canvas.flush_events()
    return frame, fig


def plot_episodes(episodes: Mapping[str, Episode], path: str | Path, title: str) -> Path:
    """A figure of episodes by task, one column each: reference and true displacement, the
    tracking error (true, and as the sensor measured it) and the voltage, against time (µm, kV).
    Written to ``path`` (the format from its suffix, ``.png`` or ``.svg`` ...); returns it."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    n = len(episodes)
    fig, axes = plt.subplots(3, n, figsize=(3.2 * n + 0.8, 6.0), sharex="col", squeeze=False, dpi=100)
    for column, (task, episode) in zip(axes.T, episodes.items(), strict=True):
        ax_x, ax_e, ax_v = column
        ax_x.plot(episode.t, episode.x_ref / UM, "b--", lw=1.0, label="reference")
        ax_x.plot(episode.t, episode.x / UM, "k-", lw=0.8, label="displacement")
        ax_e.plot(episode.t, (episode.x_meas - episode.x_ref) / UM, color="0.6", lw=0.5, label="measured")
        ax_e.plot(episode.t, (episode.x - episode.x_ref) / UM, "k-", lw=0.8, label="true")
        ax_v.plot(episode.t, episode.voltage / 1e3, "r-", lw=0.8)
        failure = f", {episode.failure}" if episode.failure else ""
        ax_x.set_title(f"{task}: e_rms {episode.metrics['e_rms']:.3g} µm{failure}", fontsize=9)
        ax_v.set_xlabel("t (s)")
    axes[0, 0].set_ylabel("x (µm)")
    axes[1, 0].set_ylabel("error (µm)")
    axes[2, 0].set_ylabel("Φ (kV)")
    axes[0, 0].legend(loc="upper left", fontsize=7)
    axes[1, 0].legend(loc="upper left", fontsize=7)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)
    return path
