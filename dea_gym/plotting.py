"""Matplotlib figures: the env's live plot (µm and kV at the edge, SI inside)."""

from __future__ import annotations

import numpy as np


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
