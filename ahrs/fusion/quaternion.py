"""The default filter: a quaternion complementary filter with online gyro-bias estimation.

First version (Mahony-style explicit complementary filter: Mahony, Hamel, Pflimlin 2008):
gyro integration, accelerometer correction of inclination, magnetometer correction of heading
only (the field's horizontal part, so a disturbed field cannot tilt the attitude).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from .. import quat
from ..types import Estimate, Vec3

GRAVITY_M_S2 = 9.80665


@dataclass(frozen=True)
class QuaternionSettings:
    kp_accel: float = 1.0          # 1/s, inclination correction gain
    kp_mag: float = 0.5            # 1/s, heading correction gain
    ki_bias: float = 0.02          # 1/s², gyro-bias integral gain
    max_dt_s: float = 0.1          # longer gaps are clamped (and flagged)


class QuaternionFilter:
    name = "quaternion"

    def __init__(self, settings: QuaternionSettings | None = None):
        self.settings = settings or QuaternionSettings()
        self.reset()

    def reset(self) -> None:
        self._q = quat.IDENTITY
        self._bias = (0.0, 0.0, 0.0)
        self._rate = (0.0, 0.0, 0.0)
        self._t_s: float | None = None
        self._started = False
        self._accel: Vec3 | None = None
        self._mag: Vec3 | None = None

    def _initialise(self, accel: Vec3, mag: Vec3 | None) -> None:
        # Down is -accel (specific force points up at rest); north from the field's horizontal part.
        d = _unit((-accel[0], -accel[1], -accel[2]))
        if d is None:
            return
        m = mag if mag is not None else _any_perpendicular(d)
        e = _unit(_cross(d, m))
        if e is None:
            e = _unit(_cross(d, _any_perpendicular(d)))
        n = _cross(e, d)
        # Rows of R_ned_sensor are the NED axes expressed in the sensor frame.
        self._q = quat.from_matrix((n, e, d))
        self._started = True

    def update(self, t_s: float, gyro_rad_s: Vec3 | None, accel_m_s2: Vec3 | None,
               mag: Vec3 | None) -> None:
        if accel_m_s2 is not None:
            self._accel = accel_m_s2
        if mag is not None:
            self._mag = mag
        if not self._started:
            if self._accel is not None:
                self._initialise(self._accel, self._mag)
            self._t_s = t_s
            return
        dt = 0.0 if self._t_s is None else t_s - self._t_s
        dt = min(max(dt, 0.0), self.settings.max_dt_s)
        self._t_s = t_s
        if gyro_rad_s is None or dt == 0.0:
            return
        s = self.settings
        ex = ey = ez = 0.0
        if accel_m_s2 is not None:
            a = _unit(accel_m_s2)
            if a is not None:
                # Predicted "up" in the sensor frame: R^T (0,0,-1).
                up = quat.rotate(quat.conj(self._q), (0.0, 0.0, -1.0))
                c = _cross(a, up)
                ex, ey, ez = ex + s.kp_accel * c[0], ey + s.kp_accel * c[1], ez + s.kp_accel * c[2]
        if mag is not None:
            m_ned = quat.rotate(self._q, mag)
            h = math.hypot(m_ned[0], m_ned[1])
            if h > 0:
                # Heading error about NED down, mapped back into the sensor frame.
                err = math.atan2(m_ned[1], m_ned[0])          # field east component -> yaw error
                down = quat.rotate(quat.conj(self._q), (0.0, 0.0, 1.0))
                k = -s.kp_mag * err
                ex, ey, ez = ex + k * down[0], ey + k * down[1], ez + k * down[2]
        b = self._bias
        b = (b[0] - s.ki_bias * ex * dt, b[1] - s.ki_bias * ey * dt, b[2] - s.ki_bias * ez * dt)
        self._bias = b
        w = (gyro_rad_s[0] - b[0], gyro_rad_s[1] - b[1], gyro_rad_s[2] - b[2])
        self._rate = w
        wc = (w[0] + ex, w[1] + ey, w[2] + ez)
        dq = quat.from_axis_angle(wc, dt * math.sqrt(wc[0] ** 2 + wc[1] ** 2 + wc[2] ** 2))
        self._q = quat.normalize(quat.mul(self._q, dq))

    def estimate(self) -> Estimate:
        return Estimate(t_s=self._t_s or 0.0, q_ned_sensor=self._q, rate_rad_s=self._rate,
                        converged=self._started)


def _cross(a: Vec3, b: Vec3) -> Vec3:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _unit(v: Vec3) -> Vec3 | None:
    n = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    if n == 0.0 or not math.isfinite(n):
        return None
    return (v[0] / n, v[1] / n, v[2] / n)


def _any_perpendicular(d: Vec3) -> Vec3:
    return (1.0, 0.0, 0.0) if abs(d[0]) < 0.9 else (0.0, 1.0, 0.0)
