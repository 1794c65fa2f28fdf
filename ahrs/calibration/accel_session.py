"""Accelerometer six-pose calibration session, the ArduPilot way (reference/mavlink.md §6.b).

No threads, no I/O, time passed in. How the MAVLink layer drives it:
    s = AccelCalSession(m_s2_per_count); s.start(now_s)
    while s.state is WAITING:  prompt s.requested_pose (ACCELCAL_VEHICLE_POS value; .prompt text),
                               then on the user's confirmation: s.confirm_pose(now_s, k) -> bool
                               (False: k is not the pose asked for, ACK FAILED)
    on every accel sample:     s.add_sample(sample, now_s)      # AccelSample (uses .raw) or raw counts
    periodically:              s.update(now_s)                  # timeouts
    show:                      s.progress_pct, s.message, s.last_rejection
    when s.state.done:         s.result (AccelFit), s.failure; apply with s.result.to_model(scale)
    abort:                     s.cancel()
The face actually up is detected: if the user placed another pending face, that pose is recorded
instead; a face already done is refused (DUPLICATE_POSE) and asked again; a window that never
becomes still within `still_timeout_s` is refused (MOVING). After `max_rejections` refusals the
session fails with the last reason.
"""
from __future__ import annotations

from .accel import (G_M_S2, MAX_POSE_STD_G, AccelFit, AccelPose, accel_pose_from_counts, fit_accel_six_pose)
from .faces import FACE_POSES, AccelCalPose
from .session_base import Session
from .status import FitStatus, SessionState
from .window import StillWindow, vector_of

SAMPLE_TIMEOUT_S = 2.0
STILL_TIMEOUT_S = 10.0


class AccelCalSession(Session):
    """Collects one still pose per board face (LEVEL, LEFT, RIGHT, NOSEDOWN, NOSEUP, BACK), then fits."""

    def __init__(self, m_s2_per_count: float, window_samples: int = 200, max_rejections: int = 5,
                 still_timeout_s: float = STILL_TIMEOUT_S, sample_timeout_s: float = SAMPLE_TIMEOUT_S):
        if not m_s2_per_count > 0:
            raise ValueError("m_s2_per_count must be positive")
        self.m_s2_per_count = m_s2_per_count
        self.counts_per_g = G_M_S2 / m_s2_per_count
        self._window = StillWindow(window_samples, MAX_POSE_STD_G * self.counts_per_g)
        self.max_rejections = max_rejections
        self.still_timeout_s, self.sample_timeout_s = still_timeout_s, sample_timeout_s
        super().__init__()
        self.poses: dict[AccelCalPose, AccelPose] = {}
        self.result: AccelFit | None = None
        self.last_rejection = FitStatus.OK
        self.rejections = 0
        self._t_confirm_s = self._t_last_s = 0.0

    # -- events -----------------------------------------------------------------------------
    def start(self, now_s: float) -> None:
        """Begin (or restart); asks for the first pose (LEVEL)."""
        self.poses, self.result, self.failure = {}, None, FitStatus.OK
        self.last_rejection, self.rejections = FitStatus.OK, 0
        self._wait()

    def confirm_pose(self, now_s: float, pose: int | None = None) -> bool:
        """The user says the board is placed. `pose`: the ACCELCAL_VEHICLE_POS confirmed (None = any).

        Returns True and starts collecting if waiting and `pose` is the one asked for.
        """
        if self.state is not SessionState.WAITING or (pose is not None and pose != self.requested_pose):
            return False
        self._window.reset()
        self.state, self.message = SessionState.COLLECTING, "hold still"
        self._t_confirm_s = self._t_last_s = now_s
        return True

    def add_sample(self, sample, now_s: float) -> None:
        """Feed one accelerometer sample: AccelSample (its `raw` counts) or a raw-count 3-vector."""
        self.update(now_s)
        if self.state is not SessionState.COLLECTING:
            return
        self._t_last_s = now_s
        window = self._window.add(vector_of(sample, "raw"))
        if self._window.moved:
            self.message = "detected motion, hold still"
        if window is not None:
            self._take_pose(accel_pose_from_counts(window, self.counts_per_g))

    def update(self, now_s: float) -> None:
        """Check the timeouts (call periodically)."""
        if self.state is not SessionState.COLLECTING:
            return
        if now_s - self._t_last_s > self.sample_timeout_s:
            self._finish_failed(FitStatus.TIMEOUT, f"no accelerometer samples for {now_s - self._t_last_s:.1f} s")
        elif now_s - self._t_confirm_s > self.still_timeout_s:
            self._reject(FitStatus.MOVING, "the board did not stay still: place it and hold it still")

    # -- what to show -------------------------------------------------------------------------
    @property
    def requested_pose(self) -> AccelCalPose | None:
        """The pose asked for next (first pending in ArduPilot's order), None when all are done."""
        return next((p for p in AccelCalPose if p not in self.poses), None)

    @property
    def pending_poses(self) -> list[AccelCalPose]:
        return [p for p in AccelCalPose if p not in self.poses]

    def _progress_pct(self) -> float:
        fill = self._window.fill if self.state is SessionState.COLLECTING else 0.0
        return min(99.0, 100.0 * (len(self.poses) + fill) / len(AccelCalPose))

    # -- internals --------------------------------------------------------------------------
    def _take_pose(self, pose: AccelPose) -> None:
        if not pose.status.ok:
            self._reject(pose.status, pose.message)
            return
        which = FACE_POSES[pose.face]
        if which in self.poses:
            self._reject(FitStatus.DUPLICATE_POSE, f"{which.name} is already done: turn the board to "
                         f"{self.requested_pose.name}")
            return
        self.poses[which] = pose
        self.message = f"{which.name} done"
        if self.requested_pose is None:
            self._fit()
        else:
            self._wait()

    def _fit(self) -> None:
        fit = fit_accel_six_pose([self.poses[p] for p in AccelCalPose], self.counts_per_g)
        self.result = fit
        if fit.ok:
            self.state, self.failure, self.message = SessionState.SUCCESS, FitStatus.OK, fit.message
        else:
            self._finish_failed(fit.status, fit.message)

    def _reject(self, status: FitStatus, message: str) -> None:
        self.last_rejection, self.rejections = status, self.rejections + 1
        if self.rejections >= self.max_rejections:
            self._finish_failed(status, message)
        else:
            self._wait(message)

    def _wait(self, message: str = "") -> None:
        self.state = SessionState.WAITING
        pose = self.requested_pose
        self.message = (message + "; " if message else "") + (pose.prompt if pose else "")

    def _finish_failed(self, status: FitStatus, message: str) -> None:
        self.state, self.failure, self.message = SessionState.FAILED, status, message
