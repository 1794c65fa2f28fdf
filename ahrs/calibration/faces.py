"""Board faces and ArduPilot's six accelerometer-calibration poses, in the sensor frame.

Sensor frame (ahrs/types.py): chip axes, right-handed; flat board, component side up, X forward:
X forward, Y left, Z up. The accelerometer reads specific force, +1 g on the axis pointing up.

ArduPilot's poses (MAVLink ACCELCAL_VEHICLE_POS, reference/mavlink.md §6.b) on a flat-mounted
board: LEVEL = +Z up; on its LEFT side = left side down, so Y (left) points down: -Y up; RIGHT =
+Y up; NOSEDOWN = -X up; NOSEUP = +X up; on its BACK = upside down: -Z up.
"""
from __future__ import annotations

import math
from enum import Enum, IntEnum

import numpy as np

from ..types import Vec3


class Face(Enum):
    """Which sensor axis points up; the value is the expected specific force in g."""

    POS_X = (1.0, 0.0, 0.0)
    NEG_X = (-1.0, 0.0, 0.0)
    POS_Y = (0.0, 1.0, 0.0)
    NEG_Y = (0.0, -1.0, 0.0)
    POS_Z = (0.0, 0.0, 1.0)
    NEG_Z = (0.0, 0.0, -1.0)

    @property
    def up_g(self) -> Vec3:
        return self.value


class AccelCalPose(IntEnum):
    """MAVLink ACCELCAL_VEHICLE_POS values, in the order ArduPilot asks for them."""

    LEVEL = 1
    LEFT = 2
    RIGHT = 3
    NOSEDOWN = 4
    NOSEUP = 5
    BACK = 6

    @property
    def face(self) -> Face:
        return POSE_FACES[self]

    @property
    def prompt(self) -> str:
        """ArduPilot's STATUSTEXT prompt, exact prefix kept for MAVProxy/QGC (reference §6.b)."""
        return f"Place vehicle {POSE_WORDS[self]} and press any key."


POSE_FACES: dict[AccelCalPose, Face] = {
    AccelCalPose.LEVEL: Face.POS_Z, AccelCalPose.LEFT: Face.NEG_Y, AccelCalPose.RIGHT: Face.POS_Y,
    AccelCalPose.NOSEDOWN: Face.NEG_X, AccelCalPose.NOSEUP: Face.POS_X, AccelCalPose.BACK: Face.NEG_Z,
}
POSE_WORDS: dict[AccelCalPose, str] = {
    AccelCalPose.LEVEL: "level", AccelCalPose.LEFT: "on its LEFT side",
    AccelCalPose.RIGHT: "on its RIGHT side", AccelCalPose.NOSEDOWN: "nose DOWN",
    AccelCalPose.NOSEUP: "nose UP", AccelCalPose.BACK: "on its BACK",
}
FACE_POSES: dict[Face, AccelCalPose] = {f: p for p, f in POSE_FACES.items()}

FACE_TOLERANCE_DEG = 25.0   # a pose more tilted than this from every face has no face up


def detect_face(mean_reading, tolerance_deg: float = FACE_TOLERANCE_DEG) -> Face | None:
    """The face whose up axis is nearest the measured specific-force direction, or None.

    `mean_reading`: mean accelerometer reading, any units (only its direction is used; raw counts
    are fine because the scale errors are small). None when the direction is more than
    `tolerance_deg` from every face or the vector is zero.
    """
    v = np.asarray(mean_reading, dtype=float)
    n = float(np.linalg.norm(v))
    if n == 0.0 or not math.isfinite(n):
        return None
    u = v / n
    axis = int(np.argmax(np.abs(u)))
    if math.degrees(math.acos(min(1.0, abs(float(u[axis]))))) > tolerance_deg:
        return None
    sign = "POS" if u[axis] > 0 else "NEG"
    return Face[f"{sign}_{'XYZ'[axis]}"]
