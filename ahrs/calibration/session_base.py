"""What every sample-collecting calibration session shares: its state, result, failure, message,
how it is cancelled and how it reports progress (gyro, level, six-pose accel, flat compass).

A session subclass sets `state` as it goes and implements `_progress_pct()` for the states that are
not SUCCESS (SUCCESS is always 100 %). No threads, no I/O, time passed in (STYLE §4.4, §4.7).
"""
from __future__ import annotations

from .status import FitStatus, SessionState


class Session:
    def __init__(self) -> None:
        self.state = SessionState.IDLE
        self.result = None
        self.failure = FitStatus.OK
        self.message = ""

    def cancel(self) -> None:
        """Abort: CANCELLED unless already done (a finished result stays as it was)."""
        if not self.state.done:
            self.state, self.failure, self.message = SessionState.CANCELLED, FitStatus.CANCELLED, "cancelled"

    @property
    def progress_pct(self) -> float:
        return 100.0 if self.state is SessionState.SUCCESS else self._progress_pct()

    def _progress_pct(self) -> float:
        raise NotImplementedError
