"""Statistics of a window of 3-axis samples: mean, spread, and the stationarity test.

Used by every "hold still" step (accelerometer poses, level trim, gyro zero rate). Pure numpy.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..types import Vec3


@dataclass(frozen=True)
class WindowStats:
    """Mean and spread of one window, per axis, in the units of the samples."""

    mean: Vec3
    std: Vec3                 # per-axis standard deviation (ddof=0)
    peak_dev: Vec3            # per-axis largest |sample - mean|
    n_samples: int

    def still(self, max_std: float) -> bool:
        """True when no axis's standard deviation exceeds `max_std` (same units as the samples)."""
        return max(self.std) <= max_std


def as_samples(samples, what: str = "samples") -> np.ndarray:
    """Samples as a float (n, 3) array; ValueError when the shape is wrong or values are not finite."""
    a = np.asarray(samples, dtype=float)
    if a.ndim != 2 or a.shape[1] != 3:
        raise ValueError(f"{what} must be an (n, 3) array, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{what} contain NaN or infinite values")
    return a


def window_stats(samples) -> WindowStats:
    """Mean, standard deviation and peak deviation per axis of an (n, 3) window (n >= 1)."""
    a = as_samples(samples)
    if len(a) == 0:
        raise ValueError("a window needs at least one sample")
    mean = a.mean(axis=0)
    dev = a - mean
    return WindowStats(tuple(float(v) for v in mean), tuple(float(v) for v in dev.std(axis=0)),
                       tuple(float(v) for v in np.abs(dev).max(axis=0)), int(len(a)))
