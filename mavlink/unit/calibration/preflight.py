"""MAV_CMD_PREFLIGHT_CALIBRATION (241): which calibration a request asks for (reference/mavlink.md
§6.0, result codes §6.g).

    p1=1 gyro (§6.a)        p5=1 accelerometer six poses (§6.b)   p5=2 level (§6.c)
    p5=4 simple accel (§6.d) p2=1 flat compass, the paper's eq. 4–6 (§6.e Recommend)
    p2=76 / p5=76 force-save: ACCEPTED (our results are valid as soon as they are written)
    all zero: cancel the running calibration (PX4, MAVSDK `cancel()`, MAVProxy
              `long PREFLIGHT_CALIBRATION`): ACCEPTED, and the running flow ends with CANCELLED
              (its own ACK) and "[cal] calibration cancelled"
A new calibration while the six-pose one waits for the user between poses replaces it (the user
who types `accelcal` again, or starts another calibration, has left the old one).
Refused: another calibration running → TEMPORARILY_REJECTED; more than one sensor, or a value we
do not implement (temperature cals p1=3/p5=3, baro p3, RC p4, p6, p7) → DENIED with a STATUSTEXT.
NaN (MAVSDK's "unset") is 0.
"""
from __future__ import annotations

from mavlink.protocol.codec import M
from mavlink.unit.calibration.accel import AccelFlow
from mavlink.unit.calibration.gyro import GyroFlow
from mavlink.unit.calibration.level import LevelFlow, SimpleAccelFlow
from mavlink.unit.calibration.planar import PlanarMagFlow

FLOWS = {(1, 1): GyroFlow, (5, 1): AccelFlow, (5, 2): LevelFlow, (5, 4): SimpleAccelFlow, (2, 1): PlanarMagFlow}
FORCE_SAVE = 76
NAMES = {1: "gyro", 2: "compass", 3: "ground pressure", 4: "RC", 5: "accelerometer", 6: "p6", 7: "p7"}


def requested(params: list[float | None]) -> list[tuple[int, int]]:
    """(param number, value) of every non-zero parameter."""
    out = []
    for i, p in enumerate(params, start=1):
        v = int(round(p or 0.0))
        if v:
            out.append((i, v))
    return out


def install(service, calibrator) -> None:
    def on_preflight(req) -> int | None:
        asked = requested(req.params)
        if not asked:
            calibrator.cancel()
            return M.MAV_RESULT_ACCEPTED
        if len(asked) > 1:
            calibrator.text("Calibration refused: only one sensor per command", M.MAV_SEVERITY_WARNING)
            return M.MAV_RESULT_DENIED
        which = asked[0]
        if which[1] == FORCE_SAVE and which[0] in (2, 5):
            return M.MAV_RESULT_ACCEPTED
        flow_cls = FLOWS.get(which)
        if flow_cls is None:
            calibrator.text(f"Calibration refused: {NAMES[which[0]]} value {which[1]} is not supported",
                            M.MAV_SEVERITY_WARNING)
            return M.MAV_RESULT_DENIED
        if not calibrator.make_room():
            calibrator.text("Calibration refused: another calibration is running (cancel it with an "
                            "all-zero PREFLIGHT_CALIBRATION)", M.MAV_SEVERITY_WARNING)
            return M.MAV_RESULT_TEMPORARILY_REJECTED
        calibrator.begin(flow_cls(calibrator, req))
        return None                                    # the flow sends its own ACKs

    service.register_command(M.MAV_CMD_PREFLIGHT_CALIBRATION, on_preflight)
