"""Gyroscope zero-rate level R0 and drift threshold R_TH (SPEC §2.3, eq. 7–8).

The driver already applies the sensitivity SC, so eq. 7 is used in SI form:
    R_T = SC·(R_m − R_0) = SC·R_m − SC·R_0        (rates in rad/s, R0 in rad/s)
eq. 8 zeroes an axis while |R_m − R_0| < R_TH; R_TH is the largest |R_m − R_0| seen at rest
(the paper: over about 50 samples, per axis). The threshold hides slow true rotation, so the
model carries `threshold_enabled` (SPEC: "a parameter that can be turned off").

Pure: numpy only, no I/O. Failures are a `FitStatus` on the result.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..types import Vec3
from .models import GyroModel
from .status import FitStatus, require_ok
from .window import as_samples, window_stats

MIN_REST_SAMPLES = 50                      # SPEC §2.3: R0 from 50–200 samples
MAX_REST_SAMPLES = 200
MAX_REST_STD_RAD_S = math.radians(0.5)     # per-axis std above this: moved (noise ~0.03 °/s at 100 Hz)
MAX_REST_PEAK_RAD_S = math.radians(3.0)    # any sample further than this from R0: moved (a bump)
MAX_ZERO_RATE_RAD_S = math.radians(100.0)  # |R0| beyond this is not a zero-rate level (L3G4200D: ±75 dps at 2000 dps)


@dataclass(frozen=True)
class GyroFit:
    """R0 and R_TH per axis (rad/s), the rest noise (quality figure), and a status."""

    status: FitStatus
    message: str = ""
    zero_rate_rad_s: Vec3 = (0.0, 0.0, 0.0)
    threshold_rad_s: Vec3 = (0.0, 0.0, 0.0)
    noise_rad_s: Vec3 = (math.nan, math.nan, math.nan)    # per-axis std of the rest window
    n_samples: int = 0

    @property
    def ok(self) -> bool:
        return self.status.ok

    def to_model(self, threshold_enabled: bool = True) -> GyroModel:
        """The run-time model; raises CalibrationFailed if the fit failed."""
        require_ok(self.status, f"gyro calibration failed: {self.message}")
        return GyroModel(self.zero_rate_rad_s, self.threshold_rad_s, threshold_enabled)


def fit_gyro_zero_rate(rates_rad_s, threshold_samples: int = MIN_REST_SAMPLES,
                       max_std_rad_s: float = MAX_REST_STD_RAD_S,
                       max_peak_rad_s: float = MAX_REST_PEAK_RAD_S) -> GyroFit:
    """R0 = mean of the rest samples (eq. 7's R_0); R_TH = max |R_m − R_0| (eq. 8) per axis.

    `rates_rad_s`: (n, 3) gyro rates at rest, sensor frame, n >= 50 (the first 200 are used,
    as SPEC §2.3). R_TH is taken over the first `threshold_samples` (the paper's ~50).
    Returns OK, TOO_FEW_SAMPLES, MOVING (spread or a bump beyond the limits) or OUT_OF_BOUNDS.
    """
    a = as_samples(rates_rad_s, "rates_rad_s")
    if len(a) < MIN_REST_SAMPLES:
        return GyroFit(FitStatus.TOO_FEW_SAMPLES, f"{len(a)} rest samples, need {MIN_REST_SAMPLES}",
                       n_samples=len(a))
    a = a[:MAX_REST_SAMPLES]
    st = window_stats(a)
    if not st.still(max_std_rad_s) or max(st.peak_dev) > max_peak_rad_s:
        return GyroFit(FitStatus.MOVING, f"moved during gyro calibration: std "
                       f"{math.degrees(max(st.std)):.3f} °/s, peak {math.degrees(max(st.peak_dev)):.2f} °/s",
                       st.mean, noise_rad_s=st.std, n_samples=st.n_samples)
    r0 = np.asarray(st.mean)
    th = np.abs(a[:max(1, threshold_samples)] - r0).max(axis=0)
    fit = dict(zero_rate_rad_s=st.mean, threshold_rad_s=tuple(float(v) for v in th),
               noise_rad_s=st.std, n_samples=st.n_samples)
    if np.abs(r0).max() > MAX_ZERO_RATE_RAD_S:
        return GyroFit(FitStatus.OUT_OF_BOUNDS, f"zero-rate level {np.degrees(r0).round(1).tolist()} °/s "
                       "is beyond the chip's range", **fit)
    return GyroFit(FitStatus.OK, f"R0 from {st.n_samples} samples, noise "
                   f"{math.degrees(max(st.std)):.3f} °/s", **fit)
