"""The simulated board's true attitude, in the frames ATTITUDE uses, to compare with what arrived.

`Truth` is what a perfect unit would send at one `time_boot_ms`: the board's true orientation
taken through the unit's own mounting (AHRS_ORIENT, AHRS_TRIM_X/Y) and declination (MAG_DECL) as
they are set at the moment it is asked, so it is directly comparable with an ATTITUDE message
(FRD body relative to NED, roll/pitch/yaw in rad, body rates in rad/s; README "Frames and units").
"""
from __future__ import annotations

from dataclasses import dataclass
import math

from ahrs import quat
from ahrs.types import Quat


@dataclass(frozen=True)
class Truth:
    time_boot_ms: int
    q_ned_body: Quat                  # (w, x, y, z): FRD body vectors into NED
    roll_rad: float
    pitch_rad: float
    yaw_rad: float
    rollspeed_rad_s: float
    pitchspeed_rad_s: float
    yawspeed_rad_s: float

    @classmethod
    def of(cls, time_boot_ms: int, q_ned_body: Quat, rate_body_rad_s) -> "Truth":
        roll, pitch, yaw = quat.to_euler_zyx(q_ned_body)
        return cls(int(time_boot_ms), tuple(float(v) for v in q_ned_body), roll, pitch, yaw,
                   *(float(v) for v in rate_body_rad_s))

    @property
    def roll_deg(self) -> float:
        return math.degrees(self.roll_rad)

    @property
    def pitch_deg(self) -> float:
        return math.degrees(self.pitch_rad)

    @property
    def yaw_deg(self) -> float:
        return math.degrees(self.yaw_rad)

    def error_deg(self, attitude) -> float:
        """The whole rotation (degrees) between this truth and an ATTITUDE message (anything with
        roll, pitch, yaw in rad): tilt and heading together, free of angle wrap-around."""
        q = quat.from_euler_zyx(attitude.roll, attitude.pitch, attitude.yaw)
        return math.degrees(abs(quat.angle_between(self.q_ned_body, q)))

    def tilt_error_deg(self, attitude) -> float:
        """The angle (degrees) between the true and the reported 'down' in the body: roll and
        pitch only, heading ignored (it converges more slowly, on the magnetometer)."""
        def down_in_body(q: Quat):
            return quat.rotate(quat.conj(q), (0.0, 0.0, 1.0))
        a = down_in_body(self.q_ned_body)
        b = down_in_body(quat.from_euler_zyx(attitude.roll, attitude.pitch, attitude.yaw))
        dot = max(-1.0, min(1.0, a[0] * b[0] + a[1] * b[1] + a[2] * b[2]))
        return math.degrees(math.acos(dot))

    def to_json(self) -> dict:
        return {"time_boot_ms": self.time_boot_ms, "q_ned_body": list(self.q_ned_body),
                "rate_body_rad_s": [self.rollspeed_rad_s, self.pitchspeed_rad_s, self.yawspeed_rad_s]}

    @classmethod
    def from_json(cls, d: dict) -> "Truth":
        return cls.of(d["time_boot_ms"], tuple(d["q_ned_body"]), d["rate_body_rad_s"])
