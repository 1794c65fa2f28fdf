"""Result statuses shared by every calibration fit and session.

Every fit returns a result carrying a `FitStatus`; a failed result is data (its numbers are
kept for reporting) and cannot be turned into a run-time model: `to_model()` raises
`ahrs.errors.CalibrationFailed(status, message)`. So a bad calibration is never applied
silently, and the caller's current models stay untouched.

`MagCalStatus` mirrors MAVLink's MAG_CAL_STATUS value for value (reference: MAVLink common.xml),
so the MAVLink layer can put it straight into MAG_CAL_PROGRESS / MAG_CAL_REPORT.

Imports nothing from the rest of the project but `ahrs.errors`.
"""
from __future__ import annotations

from enum import Enum, IntEnum

from ..errors import CalibrationFailed


class FitStatus(str, Enum):
    """Why a fit or a collected window was accepted or refused (one distinct value per cause)."""

    OK = "ok"
    TOO_FEW_SAMPLES = "too_few_samples"          # fewer samples or poses than the method needs
    MOVING = "moving"                            # a window that had to be still was not
    DUPLICATE_POSE = "duplicate_pose"            # two poses with the same orientation
    DEGENERATE = "degenerate"                    # poses/samples do not span what the fit needs
    NOT_ON_FACE = "not_on_face"                  # no board face is up within the tolerance
    POOR_COVERAGE = "poor_coverage"              # too few orientations seen (sphere / turn)
    NOT_LEVEL = "not_level"                      # a flat-rotation method saw tilt
    NOT_CONVERGED = "not_converged"              # the iterative fit did not converge
    OUT_OF_BOUNDS = "out_of_bounds"              # scale/offset/tilt outside physical bounds
    FIELD_IMPLAUSIBLE = "field_implausible"      # fitted field strength outside Earth's range
    OFFSETS_TOO_LARGE = "offsets_too_large"      # hard-iron offsets beyond the limit
    DIAG_SCALING = "diag_scaling"                # soft-iron diagonal/off-diagonal out of range
    RESIDUAL_HIGH = "residual_high"              # the fit's residual is above the tolerance
    TIMEOUT = "timeout"                          # a session stopped receiving samples
    CANCELLED = "cancelled"                      # the caller cancelled the session

    @property
    def ok(self) -> bool:
        return self is FitStatus.OK


class MagCalStatus(IntEnum):
    """MAVLink MAG_CAL_STATUS: names and values as pymavlink's MAG_CAL_* constants (common dialect)."""

    NOT_STARTED = 0
    WAITING_TO_START = 1
    RUNNING_STEP_ONE = 2
    RUNNING_STEP_TWO = 3
    SUCCESS = 4
    FAILED = 5
    FAILED_ORIENTATION = 6       # not produced here: no mounting-orientation search
    FAILED_RADIUS = 7            # field strength implausible
    FAILED_OFFSETS = 8
    FAILED_DIAG_SCALING = 9
    FAILED_RESIDUALS_HIGH = 10

    @property
    def running(self) -> bool:
        return self in (MagCalStatus.WAITING_TO_START, MagCalStatus.RUNNING_STEP_ONE,
                        MagCalStatus.RUNNING_STEP_TWO)

    @property
    def failed(self) -> bool:
        return self is MagCalStatus.FAILED or self >= MagCalStatus.FAILED_ORIENTATION


# Which MAG_CAL_STATUS a fit failure is reported as (ArduPilot has one FAILED for the rest).
MAG_STATUS_OF_FIT: dict[FitStatus, MagCalStatus] = {
    FitStatus.OK: MagCalStatus.SUCCESS,
    FitStatus.FIELD_IMPLAUSIBLE: MagCalStatus.FAILED_RADIUS,
    FitStatus.OFFSETS_TOO_LARGE: MagCalStatus.FAILED_OFFSETS,
    FitStatus.DIAG_SCALING: MagCalStatus.FAILED_DIAG_SCALING,
    FitStatus.RESIDUAL_HIGH: MagCalStatus.FAILED_RESIDUALS_HIGH,
}


def mag_status_of(fit_status: FitStatus) -> MagCalStatus:
    """MAG_CAL_STATUS for a fit outcome: the specific failure where MAVLink has one, else FAILED."""
    return MAG_STATUS_OF_FIT.get(fit_status, MagCalStatus.FAILED)


def require_ok(status: FitStatus, message: str) -> None:
    """Raise `CalibrationFailed(status, message)` unless `status` is OK (used by `to_model`)."""
    if not status.ok:
        raise CalibrationFailed(status.value, message)


class SessionState(str, Enum):
    """Where a calibration session is (gyro, accel, level, flat-mag sessions)."""

    IDLE = "idle"                    # not started, or reset
    WAITING = "waiting"              # waiting for the user (pose confirmation)
    COLLECTING = "collecting"        # feed samples
    SUCCESS = "success"              # `result` holds an OK fit
    FAILED = "failed"                # `result` (if any) and `failure` say why
    CANCELLED = "cancelled"

    @property
    def done(self) -> bool:
        return self in (SessionState.SUCCESS, SessionState.FAILED, SessionState.CANCELLED)
