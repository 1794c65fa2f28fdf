"""THE parameter table: every setting and calibration result, defined once.

Position in TABLE is the MAVLink param_index: append only, never reuse a retired name.
Names are MAVLink param_ids (<= 16 chars); ArduPilot's names where the meaning is the same.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum


class Kind(Enum):
    FLOAT = "float"
    INT = "int"          # an integer setting: carried as REAL32 with an exact integer value


@dataclass(frozen=True)
class ParamSpec:
    name: str
    kind: Kind
    default: float
    min: float
    max: float
    unit: str            # one of UNITS
    doc: str
    reboot: bool = False

    def check(self, value: float) -> float:
        """The value as this parameter holds it, or ValueError saying why it is refused."""
        from .errors import ParamOutOfRange, ParamTypeError
        if not isinstance(value, (int, float)) or isinstance(value, bool):
            raise ParamTypeError(f"{self.name}: {value!r} is not a number")
        v = float(value)
        if not math.isfinite(v):
            raise ParamTypeError(f"{self.name}: {v} is not a finite number")
        if self.kind is Kind.INT and v != round(v):
            raise ParamTypeError(f"{self.name} is an integer setting; {v:g} is not an integer")
        if not self.min <= v <= self.max:
            raise ParamOutOfRange(f"{self.name}={v:g} is out of range {self.min:g}..{self.max:g}")
        return v


UNITS = frozenset({"", "Hz", "s", "rad", "deg", "rad/s", "m/s/s", "gauss", "mgauss", "g", "baud"})

F, I = Kind.FLOAT, Kind.INT

TABLE: tuple[ParamSpec, ...] = (
    ParamSpec("SYSID_THISMAV", I, 1, 1, 255, "", "MAVLink system id of this unit", reboot=True),
    ParamSpec("MAV_COMPID", I, 1, 1, 255, "", "MAVLink component id (1 standalone, 200 beside an FC)",
              reboot=True),
    ParamSpec("MAV_PROFILE", I, 0, 0, 2, "", "identity: 0 standalone vehicle (GENERIC), 1 peripheral "
              "beside a flight controller (INVALID), 2 PX4-compatible (MAVSDK calibration)", reboot=True),
    ParamSpec("SR_ATTITUDE", F, 25, 0, 200, "Hz", "ATTITUDE rate (0 = off)"),
    ParamSpec("SR_ATT_QUAT", F, 0, 0, 200, "Hz", "ATTITUDE_QUATERNION rate (0 = off)"),
    ParamSpec("SR_SCALED_IMU", F, 10, 0, 200, "Hz", "SCALED_IMU rate (0 = off)"),
    ParamSpec("SR_RAW_IMU", F, 0, 0, 200, "Hz", "RAW_IMU rate (0 = off)"),
    ParamSpec("SR_SYS_STATUS", F, 1, 0, 50, "Hz", "SYS_STATUS rate (0 = off)"),
    ParamSpec("SR_VFR_HUD", F, 2, 0, 50, "Hz", "VFR_HUD (heading) rate (0 = off)"),
    ParamSpec("AHRS_ORIENT", I, 0, 0, 25, "", "board mounting (MAV_SENSOR_ORIENTATION numbering)"),
    ParamSpec("MAG_DECL", F, 0.0, -math.pi, math.pi, "rad", "magnetic declination, east positive: "
              "true heading = magnetic + MAG_DECL"),
)
