"""Level trim, PREFLIGHT_CALIBRATION p5=2, and the simple accelerometer calibration, p5=4
(reference/mavlink.md §6.c, §6.d; MAVProxy `ahrstrim` / `accelcalsimple`, clients.md §3.4).

Level: a still window of *calibrated* accelerometer readings (the current accel model applied),
taken into the flat-board frame of the mounting (`ahrs.frames.flat_from_sensor`, AHRS_ORIENT),
gives the board's tilt on a level vehicle; written as AHRS_TRIM_X/Y (body axes, converted from
the fit's flat-frame angles by `mavlink.unit.settings.trim_values`), applied by the service with the
mounting (`ahrs.frames.trimmed_mounting`). Success text as ArduPilot's "Trim OK: roll=… pitch=…".

Simple accel: one level pose (ArduPilot simple_accel_cal, PX4 "quick" cal): the vehicle is assumed
level, the current accel matrix is kept and the offsets are set so the reading becomes +1 g on
the axis that is up for the mounting (+Z of the flat-board frame; specific force up,
ahrs/types.py). Tilt of the surface becomes offset error, which is why the six-pose calibration
(p5=1) is the accurate one.
"""
from __future__ import annotations

import math

import numpy as np

from ahrs import frames, quat
from ahrs.calibration import prompt
from ahrs.calibration import AccelModel, LevelCalSession
from ahrs.calibration.level import G_M_S2
from ahrs.types import AccelSample
from mavlink.unit.calibration.session_flow import SessionFlow
from mavlink.unit.settings import accel_values, trim_values


def flat_frame(cal):
    """q_flat_sensor of the unit's mounting (AHRS_ORIENT): level means +Z up in that frame."""
    return frames.flat_from_sensor(cal.service.registry.get_int("AHRS_ORIENT"))


class LevelFlow(SessionFlow):
    kind, title = "level", "Level"
    prompt_action = prompt.HOLD_LEVEL
    guard_still = True
    wait_for_placing = True
    start_text = "Level calibration: keep the vehicle level and still"

    def __init__(self, cal, request):
        s = cal.settings
        self._q_flat = flat_frame(cal)
        super().__init__(cal, request, LevelCalSession(s.level_samples, still_timeout_s=s.still_timeout_s,
                                                       sample_timeout_s=s.sample_timeout_s))

    def feed(self, sample, now_s: float) -> None:
        if isinstance(sample, AccelSample):
            a = self.cal.models.accel.apply(sample.accel_m_s2)
            self.session.add_sample(quat.rotate(self._q_flat, a), now_s)

    def result_values(self) -> dict[str, float]:
        fit = self.session.result
        fit.matrix()                                   # raises CalibrationFailed unless OK
        return trim_values(fit.roll_rad, fit.pitch_rad)

    def success_text(self, values: dict[str, float]) -> str:
        return (f"Trim OK: roll={math.degrees(values['AHRS_TRIM_X']):.2f} "
                f"pitch={math.degrees(values['AHRS_TRIM_Y']):.2f}")


class _MeanLevelSession(LevelCalSession):
    """A level session that also keeps the still window's mean (m/s²)."""

    mean_m_s2 = None

    def _fit(self, window):
        self.mean_m_s2 = np.asarray(window, float).mean(axis=0)
        return super()._fit(window)


class SimpleAccelFlow(SessionFlow):
    kind, title = "accel", "Simple accelerometer"
    prompt_action = prompt.HOLD_LEVEL
    guard_still = True
    wait_for_placing = True
    start_text = "Simple accelerometer calibration: place the vehicle level and keep it still"

    def __init__(self, cal, request):
        s = cal.settings
        self._matrix = np.asarray(cal.models.accel.matrix, float)
        self._q_flat = flat_frame(cal)
        session = _MeanLevelSession(s.level_samples, still_timeout_s=s.still_timeout_s,
                                    sample_timeout_s=s.sample_timeout_s)
        super().__init__(cal, request, session)

    def feed(self, sample, now_s: float) -> None:
        if isinstance(sample, AccelSample):
            a = tuple(float(x) for x in self._matrix @ np.asarray(sample.accel_m_s2, float))
            self.session.add_sample(quat.rotate(self._q_flat, a), now_s)      # flat-board frame

    def result_values(self) -> dict[str, float]:
        self.session.result.matrix()                   # raises CalibrationFailed unless OK
        # (0, 0, g) - mean in the flat frame, taken back into the sensor frame.
        offset = quat.rotate(quat.conj(self._q_flat), tuple(float(x) for x in
                                                            np.array([0.0, 0.0, G_M_S2]) - self.session.mean_m_s2))
        model = AccelModel(tuple(tuple(float(x) for x in row) for row in self._matrix),  # type: ignore[arg-type]
                           tuple(float(x) for x in offset))  # type: ignore[arg-type]
        return accel_values(model)

    def success_text(self, values: dict[str, float]) -> str:
        ofs = ", ".join(f"{values[f'INS_ACCOFFS_{a}']:.3f}" for a in "XYZ")
        return f"Simple accelerometer calibration OK: offsets {ofs} m/s/s"
