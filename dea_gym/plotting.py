"""Matplotlib figures: the env's ``human`` window and ``dea-gym evaluate --plot`` (µm and kV at the edge)."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from dea_gym.evaluation import Episode

UM = 1e-6


def show_frame(frame: np.ndarray, fig=None):
    """Show an RGB frame (:func:`dea_gym.envs.rendering.render_frame`) in a matplotlib window, the
    env's ``human`` mode: a new window, or ``fig``'s image replaced; returns the figure."""
    import matplotlib.pyplot as plt

    if fig is None:
        plt.ion()
        fig, ax = plt.subplots(figsize=(frame.shape[1] / 80, frame.shape[0] / 80), dpi=80)
        ax.set_axis_off()
        fig.subplots_adjust(0, 0, 1, 1)
        ax.imshow(frame)
        fig.show()
    else:
        fig.axes[0].images[0].set_data(frame)
    fig.canvas.draw_idle()
    fig.canvas.flush_events()
    return fig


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
