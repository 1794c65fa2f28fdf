"""Gyro zero rate and drift threshold, PREFLIGHT_CALIBRATION p1=1 (reference/mavlink.md §6.a).

SPEC §2.3 eq. 7–8: R0 = mean of 200 raw rates at rest, R_TH = the largest |R_m − R0| per axis;
written as INS_GYROFFS_X/Y/Z and CAL_GYR_TH_X/Y/Z (rad/s). Raw driver rates (before the current
zero rate) feed the session, so a new calibration does not depend on the old one. Moving: the
session finds no still window within `still_timeout_s` and the flow fails with "moved during
calibration" (§6.a Recommend).
"""
from __future__ import annotations

import math

from ahrs.calibration import GyroCalSession
from ahrs.types import GyroSample
from ahrs.calibration import prompt
from mavlink.unit.calibration.session_flow import SessionFlow
from mavlink.unit.settings import gyro_values


class GyroFlow(SessionFlow):
    kind, title = "gyro", "Gyro"
    prompt_action = prompt.HOLD_STILL
    guard_still = True
    start_text = "Gyro calibration: hold the board still"

    def __init__(self, cal, request):
        s = cal.settings
        super().__init__(cal, request, GyroCalSession(s.gyro_samples, s.still_timeout_s, s.sample_timeout_s))

    def feed(self, sample, now_s: float) -> None:
        if isinstance(sample, GyroSample):
            self.session.add_sample(sample, now_s)

    def result_values(self) -> dict[str, float]:
        return gyro_values(self.session.result.to_model())

    def success_text(self, values: dict[str, float]) -> str:
        r0 = ", ".join(f"{math.degrees(values[f'INS_GYROFFS_{a}']):.3f}" for a in "XYZ")
        return f"Gyro calibrated: zero rate {r0} deg/s"
