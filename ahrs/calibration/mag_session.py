"""Compass calibration sessions: the 3-D fit like ArduPilot's CompassCalibrator, and the paper's flat turn.

No threads, no I/O, time passed in. `MagCalSession` (MAV_CMD_DO_START_MAG_CAL flow, reference
/mavlink.md §6.e):
    s = MagCalSession(); s.start(now_s, delay_s=0.0, retry=False)
    on every magnetometer sample:  s.add_sample(sample, now_s)   # MagSample (.field_gauss) or 3-vector
    periodically (2–5 Hz):         s.update(now_s); send s.progress()  -> MAG_CAL_PROGRESS fields
    when s.status is SUCCESS or failed: send s.report()             -> MagFit (MAG_CAL_REPORT fields)
    accept (DO_ACCEPT_MAG_CAL):    model = s.accept()   # raises CalibrationFailed unless SUCCESS
    cancel (DO_CANCEL_MAG_CAL):    s.cancel()
`status` is a MagCalStatus (MAVLink MAG_CAL_STATUS values). Step one collects `n_samples`
well-spread samples (each at least a packing distance from the others, as CompassCalibrator
does), fits a sphere and thins the buffer with the better radius; step two refills it and runs
`fit_mag_ellipsoid`. No sample for `timeout_s` while running fails the session.

`PlanarMagCalSession`: the paper's flat rotation (SPEC §2.2), one turn about Z on a level surface:
    s.start(now_s); s.add_sample(sample, now_s) ... ; s.finish(now_s) to fit early (else it fits
    itself once the whole circle is covered); s.state, s.progress_pct, s.result (PlanarMagFit).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import geodesic
from .mag_ellipsoid import (MAX_OFFSET_GAUSS, MIN_COVERAGE, TOLERANCE_MGAUSS, MagFit, fit_mag_ellipsoid,
                            sphere_centre)
from .mag_planar import PlanarMagFit, fit_mag_planar, heading_coverage
from .models import MagModel
from .session_base import Session
from .status import FitStatus, MagCalStatus, SessionState, require_ok
from .window import vector_of

MIN_TURN_SPAN_GAUSS = 0.05            # XY span a flat turn must show (the field's horizontal part is >= 0.05 gauss)
INITIAL_RADIUS_GAUSS = 0.2         # CompassCalibrator starts with a conservative 200 mgauss
SAMPLE_TIMEOUT_S = 1.0             # CompassCalibrator::check_for_timeout
STEP_ONE_SHARE_PCT = 33.3          # share of the progress bar for step one (as CompassCalibrator)


def packing_distance_fraction(n_samples: int) -> float:
    """Minimum sample spacing / radius for `n_samples` spread over a sphere (CompassCalibrator's
    circle-packing rule: theta = ½·acos(cos A / (1 − cos A)), A = 4π/(3F) + π/3, F = 2n − 4)."""
    faces = 2 * n_samples - 4
    a = 4.0 * math.pi / (3.0 * faces) + math.pi / 3.0
    theta = 0.5 * math.acos(math.cos(a) / (1.0 - math.cos(a)))
    return 2.0 * math.sin(theta / 2.0)


@dataclass(frozen=True)
class MagCalProgress:
    """MAG_CAL_PROGRESS fields this session owns (compass_id and cal_mask are the caller's)."""

    cal_status: MagCalStatus
    attempt: int
    completion_pct: int
    completion_mask: bytes            # 10 bytes, 80 geodesic sections
    direction: tuple[float, float, float] = (0.0, 0.0, 0.0)


class MagCalSession:
    """3-D compass calibration state machine (see the module docstring for the call sequence)."""

    def __init__(self, n_samples: int = 300, tolerance_mgauss: float = TOLERANCE_MGAUSS,
                 min_coverage: float = MIN_COVERAGE, max_offset_gauss: float = MAX_OFFSET_GAUSS,
                 expected_field_gauss: float | None = None, timeout_s: float = SAMPLE_TIMEOUT_S):
        if n_samples < 100:
            raise ValueError("n_samples must be at least 100")
        self.n_samples = n_samples
        self.tolerance_mgauss, self.min_coverage = tolerance_mgauss, min_coverage
        self.max_offset_gauss, self.expected_field_gauss = max_offset_gauss, expected_field_gauss
        self.timeout_s = timeout_s
        self._spacing = packing_distance_fraction(n_samples)
        self.status = MagCalStatus.NOT_STARTED
        self.attempt = 0
        self.result: MagFit | None = None
        self._retry = False
        self._reset_buffer()

    # -- events -----------------------------------------------------------------------------
    def start(self, now_s: float, delay_s: float = 0.0, retry: bool = False) -> None:
        """WAITING_TO_START until `delay_s` has passed, then RUNNING_STEP_ONE. `retry`: restart on failure."""
        self._retry, self.attempt, self.result = retry, 1, None
        self._start_after_s, self._last_s = now_s + delay_s, now_s
        self._reset_buffer()
        self.status = MagCalStatus.WAITING_TO_START

    def add_sample(self, sample, now_s: float) -> None:
        """Feed one reading (gauss, sensor frame); invalid MagSamples (overflow) are skipped."""
        self.update(now_s)
        if getattr(sample, "valid", True) is False:
            return
        if self.status is MagCalStatus.WAITING_TO_START and now_s >= self._start_after_s:
            self.status, self._last_s = MagCalStatus.RUNNING_STEP_ONE, now_s
        if self.status not in (MagCalStatus.RUNNING_STEP_ONE, MagCalStatus.RUNNING_STEP_TWO):
            return
        self._last_s = now_s
        v = np.asarray(vector_of(sample, "field_gauss"))
        if self._count < self.n_samples and self._accept(v):
            self._buf[self._count] = v
            self._count += 1
            self._mark(v)
        if self._count == self.n_samples:
            self._step_done()

    def update(self, now_s: float) -> None:
        """Check the sample timeout (call periodically, samples or not)."""
        running = self.status in (MagCalStatus.RUNNING_STEP_ONE, MagCalStatus.RUNNING_STEP_TWO)
        if running and now_s - self._last_s > self.timeout_s:
            self._fail(MagFit(FitStatus.TIMEOUT, f"no magnetometer samples for {now_s - self._last_s:.1f} s",
                              n_samples=self._count), now_s)

    def cancel(self) -> None:
        """Stop and forget (DO_CANCEL_MAG_CAL); back to NOT_STARTED."""
        self.status, self.result = MagCalStatus.NOT_STARTED, None
        self._reset_buffer()

    def accept(self) -> MagModel:
        """The fitted model (DO_ACCEPT_MAG_CAL), and back to NOT_STARTED; CalibrationFailed unless SUCCESS."""
        if self.result is None:
            require_ok(FitStatus.TOO_FEW_SAMPLES, "no compass calibration result to accept")
        model = self.result.to_model()
        self.status = MagCalStatus.NOT_STARTED
        return model

    # -- what to show -------------------------------------------------------------------------
    def progress(self) -> MagCalProgress:
        return MagCalProgress(self.status, self.attempt, int(self.completion_pct), self.completion_mask)

    def report(self) -> MagFit | None:
        """The fit once SUCCESS or failed (MAG_CAL_REPORT: status, fitness_mgauss, ofs, diag, offdiag)."""
        return self.result if self.status is MagCalStatus.SUCCESS or self.status.failed else None

    @property
    def completion_pct(self) -> float:
        if self.status is MagCalStatus.SUCCESS:
            return 100.0
        if self.status is MagCalStatus.RUNNING_STEP_ONE:
            return STEP_ONE_SHARE_PCT * self._count / self.n_samples
        if self.status is MagCalStatus.RUNNING_STEP_TWO:
            room = max(1, self.n_samples - self._kept)
            return STEP_ONE_SHARE_PCT + (99.0 - STEP_ONE_SHARE_PCT) * (self._count - self._kept) / room
        return 0.0

    @property
    def completion_mask(self) -> bytes:
        return bytes(self._mask)

    # -- internals --------------------------------------------------------------------------
    def _reset_buffer(self) -> None:
        self._buf = np.zeros((self.n_samples, 3))
        self._count = self._kept = 0
        self._radius = INITIAL_RADIUS_GAUSS
        self._centre = np.zeros(3)
        self._mask = bytearray(geodesic.MASK_BYTES)

    def _accept(self, v: np.ndarray) -> bool:
        if self._count == 0:
            return True
        d = np.linalg.norm(self._buf[: self._count] - v, axis=1)
        return bool(d.min() >= self._radius * self._spacing)

    def _mark(self, v: np.ndarray) -> None:
        s = int(geodesic.sections(v - self._centre)[0])
        if s >= 0:
            self._mask[s // 8] |= 1 << (s % 8)

    def _step_done(self) -> None:
        if self.status is MagCalStatus.RUNNING_STEP_ONE:
            samples = self._buf.copy()
            self._centre = sphere_centre(samples)
            self._radius = float(np.linalg.norm(samples - self._centre, axis=1).mean())
            self._count, self._mask = 0, bytearray(geodesic.MASK_BYTES)
            for v in samples:                                 # thin with the better radius
                if self._accept(v):
                    self._buf[self._count] = v
                    self._count += 1
                    self._mark(v)
            self._kept = self._count
            self.status = MagCalStatus.RUNNING_STEP_TWO
            return
        fit = fit_mag_ellipsoid(self._buf, self.expected_field_gauss, self.tolerance_mgauss, self.min_coverage,
                                self.max_offset_gauss)
        if fit.ok:
            self.result, self.status = fit, MagCalStatus.SUCCESS
        else:
            self._fail(fit, self._last_s)

    def _fail(self, fit: MagFit, now_s: float) -> None:
        self.result = fit
        if self._retry:
            self.attempt += 1
            self._reset_buffer()
            self.status, self._last_s = MagCalStatus.RUNNING_STEP_ONE, now_s
        else:
            self.status = fit.status


class PlanarMagCalSession(Session):
    """The paper's flat-rotation compass calibration (SPEC §2.2 eq. 4–6) as a session."""

    def __init__(self, max_samples: int = 20000, min_samples: int = 100, recheck_every: int = 25,
                 timeout_s: float = SAMPLE_TIMEOUT_S):
        self.max_samples, self.min_samples = max_samples, min_samples
        self.recheck_every, self.timeout_s = recheck_every, timeout_s
        super().__init__()
        self.result: PlanarMagFit | None = None
        self._samples: list[tuple[float, float, float]] = []
        self._coverage = 0.0
        self._last_s = 0.0

    def start(self, now_s: float) -> None:
        self._samples, self._coverage, self.result, self.failure = [], 0.0, None, FitStatus.OK
        self.state, self.message, self._last_s = SessionState.COLLECTING, "turn the board once, flat", now_s

    def add_sample(self, sample, now_s: float) -> None:
        """Feed one reading (gauss); fits by itself once every heading sector has been seen."""
        self.update(now_s)
        if self.state is not SessionState.COLLECTING or getattr(sample, "valid", True) is False:
            return
        self._last_s = now_s
        self._samples.append(vector_of(sample, "field_gauss"))
        n = len(self._samples)
        if n >= self.max_samples:
            self.finish(now_s)
        elif n >= self.min_samples and n % self.recheck_every == 0:
            a = np.asarray(self._samples)
            lo, hi = a[:, :2].min(axis=0), a[:, :2].max(axis=0)
            # a board that has not turned scatters its noise round the centre in every direction:
            # that is no coverage (issue 15: a still board "completed" the turn in 2 s)
            turned = float((hi - lo).min()) >= MIN_TURN_SPAN_GAUSS
            self._coverage = heading_coverage(a[:, :2] - (hi + lo) / 2.0) if turned else 0.0
            if self._coverage >= 1.0:
                self.finish(now_s)

    def skip(self, now_s: float) -> None:
        """A reading arrived that the caller does not use (the board is not level yet): the
        sensor is alive, so no "no samples" time-out."""
        self.update(now_s)
        if self.state is SessionState.COLLECTING:
            self._last_s = now_s

    def finish(self, now_s: float) -> None:
        """Fit what has been collected (the user says the turn is complete)."""
        if self.state is not SessionState.COLLECTING:
            return
        fit = fit_mag_planar(self._samples, self.min_samples) if self._samples else \
            PlanarMagFit(FitStatus.TOO_FEW_SAMPLES, "no samples")
        self.result, self.message = fit, fit.message
        self.state = SessionState.SUCCESS if fit.ok else SessionState.FAILED
        self.failure = fit.status

    def update(self, now_s: float) -> None:
        if self.state is SessionState.COLLECTING and now_s - self._last_s > self.timeout_s:
            self.state, self.failure = SessionState.FAILED, FitStatus.TIMEOUT
            self.message = f"no magnetometer samples for {now_s - self._last_s:.1f} s"

    def _progress_pct(self) -> float:
        return min(99.0, 100.0 * self._coverage) if self.state is SessionState.COLLECTING else 0.0


