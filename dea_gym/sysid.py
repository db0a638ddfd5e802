"""System identification: the paper's procedure, usable on simulated or measured data."""

from __future__ import annotations

import numpy as np


def frequency_response(t: np.ndarray, u: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Empirical transfer function ``Y(f) / U(f)`` of uniformly sampled records; returns ``(f Hz, H)``."""
    dt = float(np.mean(np.diff(t)))
    f = np.fft.rfftfreq(len(t), dt)
    return f, np.fft.rfft(y - np.mean(y)) / np.fft.rfft(u - np.mean(u))


def chirp_resonance(t: np.ndarray, voltage: np.ndarray, x: np.ndarray, band: tuple[float, float] = (5.0, 95.0)) -> float:
    """Resonance frequency (Hz) from a chirp experiment: the peak of ``|X(f) / U(f)|`` inside ``band``,
    where the input ``u = voltage^2`` is what the Maxwell stress is proportional to."""
    f, h = frequency_response(t, np.square(voltage), x)
    inside = (f >= band[0]) & (f <= band[1])
    return float(f[inside][np.argmax(np.abs(h[inside]))])
