"""What a running calibration asks of the person holding the board: the unit's side of the seam
between its calibration flows and whoever moves the board (a user, or the simulator's person).

The MAVLink calibration flows (mavlink/unit/calibration) publish a `CalPrompt` whenever what they
wait for changes; `mavlink.unit.calibration.Calibrator.prompt_listeners` are called with it, and
`Calibrator.prompt` is the current one. The same facts go to the ground station as STATUSTEXT and
ACCELCAL_VEHICLE_POS; this is them as data, so a listener never parses text.

    IDLE          no calibration is waiting for anything
    HOLD_STILL    keep the board still, any orientation (gyro)
    HOLD_LEVEL    keep the vehicle level and still (level trim, simple accelerometer)
    PLACE         put the vehicle on the side named by `pose` (an AccelCalPose name: LEVEL,
                  LEFT, RIGHT, NOSEDOWN, NOSEUP, BACK) and keep it still (six-pose accelerometer)
    TUMBLE        turn the board slowly through every orientation (3-D compass)
    TURN_FLAT     turn the vehicle about the vertical, on a level surface (the paper's compass)
"""
from __future__ import annotations

from dataclasses import dataclass

IDLE, HOLD_STILL, HOLD_LEVEL, PLACE, TUMBLE, TURN_FLAT = (
    "idle", "hold_still", "hold_level", "place", "tumble", "turn_flat")
ACTIONS = (IDLE, HOLD_STILL, HOLD_LEVEL, PLACE, TUMBLE, TURN_FLAT)


@dataclass(frozen=True)
class CalPrompt:
    action: str = IDLE
    pose: str | None = None          # PLACE only: the AccelCalPose name
    kind: str = ""                   # the calibration asking: gyro | accel | level | mag

    def __post_init__(self):
        if self.action not in ACTIONS:
            raise ValueError(f"unknown calibration prompt {self.action!r}; choose one of {', '.join(ACTIONS)}")
        if (self.action == PLACE) != (self.pose is not None):
            raise ValueError("a pose goes with PLACE and only with it")


IDLE_PROMPT = CalPrompt()
