"""Run-time rest detection and gyro bias re-estimation (beyond the paper; SPEC §5 "online gyro bias").

`RestDetector` decides from the gyro and accelerometer whether the board is at rest, in the way
VQF does: both signals stay close to their own low-pass values, the low-passed rate is small,
and this has lasted `min_rest_s`. `GyroBiasTracker` low-passes the rate while at rest into a
residual bias on top of the stored zero-rate calibration (GyroModel). It never changes the
stored calibration: the tracker's estimate is separate state that the fusion subtracts.

Per-sample, plain floats (cheap in CPython); no I/O, no threads; dt is passed in.
"""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

from ..types import Vec3

ZERO: Vec3 = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class RestSettings:
    gyro_deviation_rad_s: float = math.radians(2.0)   # |ω − ω_lp| limit (VQF restThGyr 2 °/s)
    max_rate_rad_s: float = math.radians(0.5)         # |ω_lp − bias| limit: slower than this counts as rest
    accel_deviation_m_s2: float = 0.5                 # |a − a_lp| limit (VQF restThAcc 0.5 m/s²)
    filter_tau_s: float = 0.5                         # low-pass time constant for ω_lp, a_lp
    min_rest_s: float = 1.5                           # conditions must hold this long (VQF restMinT)


def _lowpass(prev: Vec3, x: Vec3, alpha: float) -> Vec3:
    return (prev[0] + alpha * (x[0] - prev[0]), prev[1] + alpha * (x[1] - prev[1]), prev[2] + alpha * (x[2] - prev[2]))


def _dist(a: Vec3, b: Vec3) -> float:
    return math.sqrt((a[0] - b[0]) ** 2 + (a[1] - b[1]) ** 2 + (a[2] - b[2]) ** 2)


class RestDetector:
    """Call `update(rate_rad_s, accel_m_s2, dt_s, bias_rad_s)` per sample; read `at_rest`."""

    def __init__(self, settings: RestSettings = RestSettings()):
        self.settings = settings
        self.reset()

    def reset(self) -> None:
        self._gyro_lp: Vec3 | None = None
        self._accel_lp: Vec3 | None = None
        self.rest_time_s = 0.0
        self.at_rest = False

    def update(self, rate_rad_s: Vec3, accel_m_s2: Vec3, dt_s: float, bias_rad_s: Vec3 = ZERO) -> bool:
        """Feed one gyro rate (rad/s, after the stored zero-rate) and accelerometer reading (m/s²)."""
        if not dt_s > 0:
            raise ValueError(f"dt_s must be positive, got {dt_s}")
        s = self.settings
        if self._gyro_lp is None or self._accel_lp is None:
            self._gyro_lp, self._accel_lp = rate_rad_s, accel_m_s2
        alpha = 1.0 - math.exp(-dt_s / s.filter_tau_s)
        self._gyro_lp = _lowpass(self._gyro_lp, rate_rad_s, alpha)
        self._accel_lp = _lowpass(self._accel_lp, accel_m_s2, alpha)
        still = (_dist(rate_rad_s, self._gyro_lp) < s.gyro_deviation_rad_s
                 and _dist(self._gyro_lp, bias_rad_s) < s.max_rate_rad_s
                 and _dist(accel_m_s2, self._accel_lp) < s.accel_deviation_m_s2)
        self.rest_time_s = self.rest_time_s + dt_s if still else 0.0
        self.at_rest = self.rest_time_s >= s.min_rest_s
        return self.at_rest


class GyroBiasTracker:
    """Residual gyro bias estimated while at rest; `corrected(rate)` removes it.

    `tau_s`: time constant of the bias low-pass at rest. `max_bias_rad_s`: the estimate is clipped
    to this, so a slow steady turn mistaken for rest cannot pull it far. `delay_s`: samples are
    learnt only once rest has held `delay_s` after them (the start of a motion is never learnt).
    """

    def __init__(self, tau_s: float = 5.0, max_bias_rad_s: float = math.radians(2.0),
                 detector: RestDetector | None = None, delay_s: float = 0.5):
        self.tau_s, self.max_bias_rad_s, self.delay_s = tau_s, max_bias_rad_s, delay_s
        self.detector = detector if detector is not None else RestDetector()
        self.bias_rad_s: Vec3 = ZERO
        self._delay: deque[tuple[Vec3, float]] = deque()
        self._delay_s = 0.0

    def reset(self, bias_rad_s: Vec3 = ZERO) -> None:
        self.bias_rad_s = bias_rad_s
        self.detector.reset()
        self._delay.clear()
        self._delay_s = 0.0

    @property
    def at_rest(self) -> bool:
        return self.detector.at_rest

    def update(self, rate_rad_s: Vec3, accel_m_s2: Vec3, dt_s: float) -> Vec3:
        """Feed one sample (rate after the stored GyroModel, rad/s); returns the bias estimate."""
        if not self.detector.update(rate_rad_s, accel_m_s2, dt_s, self.bias_rad_s):
            self._delay.clear()
            self._delay_s = 0.0
            return self.bias_rad_s
        # Learn from samples `delay_s` old: the start of a motion is seen before it is learnt.
        self._delay.append((rate_rad_s, dt_s))
        self._delay_s += dt_s
        c = self.max_bias_rad_s
        while self._delay_s > self.delay_s:
            old, old_dt = self._delay.popleft()
            self._delay_s -= old_dt
            b = _lowpass(self.bias_rad_s, old, 1.0 - math.exp(-old_dt / self.tau_s))
            self.bias_rad_s = (max(-c, min(c, b[0])), max(-c, min(c, b[1])), max(-c, min(c, b[2])))
        return self.bias_rad_s

    def corrected(self, rate_rad_s: Vec3) -> Vec3:
        b = self.bias_rad_s
        return (rate_rad_s[0] - b[0], rate_rad_s[1] - b[1], rate_rad_s[2] - b[2])
