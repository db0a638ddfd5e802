"""The env's frames: the last second of the trace drawn into an RGB array with numpy alone.

A frame shows a window of ``WINDOW`` s ending now: above, the reference (blue) and the true
displacement (black) on the paper's 0-110 um range (grey lines at 0, 55 and 110 um); below, the
voltage (red) on 0-10 kV. The env records one frame per control period (``render_fps = 1 / dt``),
so a video of them plays in simulated time.
"""

from __future__ import annotations

import numpy as np

from dea_gym.hardware import V_MAX

WINDOW = 1.0
"""Seconds of trace a frame shows."""
WIDTH, HEIGHT = 320, 240
"""Size of a frame, pixels."""
X_RANGE = (-10e-6, 120e-6)
"""Displacements the upper panel spans, m (the paper's 0-110 um and a margin)."""
_SPLIT = 160
"""First row of the voltage panel."""
_BACKGROUND, _GRID = 255, 200
_REFERENCE, _DISPLACEMENT, _VOLTAGE = (40, 90, 220), (0, 0, 0), (210, 30, 30)


def _rows(values: np.ndarray, low: float, high: float, top: int, bottom: int) -> np.ndarray:
    """Pixel rows of ``values`` in a panel spanning ``[low, high]`` between rows ``top`` and ``bottom``."""
    scaled = (np.nan_to_num(values, nan=low) - low) / (high - low)
    return np.clip(np.rint(bottom - scaled * (bottom - top)), top, bottom).astype(np.int64)


def _draw_trace(frame: np.ndarray, columns: np.ndarray, rows: np.ndarray, colour) -> None:
    """A line through ``(columns[j], rows[j])``: each column filled between the rows of its samples
    and its neighbour's, so steep segments stay connected."""
    if not len(columns):
        return
    order = np.argsort(columns, kind="stable")
    columns, rows = columns[order], rows[order]
    edges = np.flatnonzero(np.diff(columns)) + 1
    starts = np.r_[0, edges]
    low = np.minimum.reduceat(rows, starts)
    high = np.maximum.reduceat(rows, starts)
    low[1:] = np.minimum(low[1:], high[:-1])  # reach the previous column's extreme: no gaps
    high[1:] = np.maximum(high[1:], low[:-1])
    cols = columns[starts]
    lengths = high - low + 1
    pixel_cols = np.repeat(cols, lengths)
    pixel_rows = np.repeat(low, lengths) + np.arange(lengths.sum()) - np.repeat(np.cumsum(lengths) - lengths, lengths)
    frame[pixel_rows, pixel_cols] = colour


def render_frame(history: np.ndarray) -> np.ndarray:
    """The frame (``(HEIGHT, WIDTH, 3)`` uint8) of rows ``(t s, x_ref m, x m, voltage V)``, the last
    of which is now."""
    frame = np.full((HEIGHT, WIDTH, 3), _BACKGROUND, dtype=np.uint8)
    top, middle, bottom = 4, _SPLIT - 6, HEIGHT - 5
    for level in (0.0, 55e-6, 110e-6):
        frame[_rows(np.array([level]), *X_RANGE, top, middle)[0], :] = _GRID
    frame[_SPLIT - 2, :] = 120
    frame[[_SPLIT + 2, bottom], :] = _GRID
    if len(history):
        t = history[:, 0]
        shown = history[t > t[-1] - WINDOW]
        start = max(t[-1] - WINDOW, 0.0)
        columns = np.clip(((shown[:, 0] - start) / WINDOW * (WIDTH - 1)).astype(np.int64), 0, WIDTH - 1)
        _draw_trace(frame, columns, _rows(shown[:, 1], *X_RANGE, top, middle), _REFERENCE)
        _draw_trace(frame, columns, _rows(shown[:, 2], *X_RANGE, top, middle), _DISPLACEMENT)
        _draw_trace(frame, columns, _rows(shown[:, 3], 0.0, V_MAX, _SPLIT + 2, bottom), _VOLTAGE)
    return frame
