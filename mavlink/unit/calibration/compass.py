"""3-D compass calibration, the ArduPilot way: DO_START/ACCEPT/CANCEL_MAG_CAL (42424/42425/42426)
with MAG_CAL_PROGRESS (191) and MAG_CAL_REPORT (192) (reference/mavlink.md §6.e; [AP-ccal];
MAVProxy `magcal`, clients.md §3.4).

Wire sequence as implemented (one compass, compass_id 0, cal_mask 1):
    GCS → COMMAND_LONG(42424, p1 mask 0|1, p2 retry, p3 autosave, p4 delay s)   (MAVProxy: 0,0,1,0 to S/0)
    unit → COMMAND_ACK(42424, ACCEPTED)   (FAILED for a mask naming a compass we do not have;
                                           TEMPORARILY_REJECTED while another calibration runs)
    unit → MAG_CAL_PROGRESS at once, then at `mag_progress_hz` while WAITING_TO_START/RUNNING_STEP_*
           (completion_pct, 80-section completion_mask, attempt; direction 0 as ArduPilot) — the first
           PROGRESS always precedes any REPORT: MAVProxy raises IndexError otherwise (clients.md §3.4)
    on the fit: SUCCESS → with autosave the COMPASS_OFS/DIA/ODI parameters are written at once
           (PARAM_VALUE, saved, applied) and autosaved=1; then MAG_CAL_REPORT at `mag_report_hz` (fitness,
           ofs = COMPASS_OFS in mgauss, diag, offdiag) until ACCEPT/CANCEL or `mag_report_timeout_s`
    GCS → COMMAND_LONG(42425, p1 mask)   → ACCEPTED: a successful result is saved (if not autosaved) and
           the reports stop; FAILED if the result failed or the fit is still running (ArduPilot),
           or the mask names another compass; ACCEPTED when there is nothing to accept (idempotent)
    GCS → COMMAND_LONG(42426, p1 mask)   → ACCEPTED, calibration and reports stop, nothing written
MAVProxy accepts on every REPORT by itself, even a failed one (it then gets FAILED and the reports
stop all the same). Samples: the driver's raw field (before hard/soft iron), SPEC §2.2 3-D fit.
"""
from __future__ import annotations

from ahrs.calibration import MagCalSession, MagCalStatus, prompt
from ahrs.calibration.prompt import CalPrompt
from ahrs.errors import CalibrationFailed
from ahrs.types import MagSample
from mavlink.protocol.codec import M
from mavlink.unit.calibration.runner import Flow
from mavlink.unit.settings import mag_values

COMPASS_ID, CAL_MASK = 0, 1


def _mask_ok(mask: float | None) -> bool:
    """p1 bitmask: 0 = all compasses; we have compass 0 only (§6.e)."""
    m = int(mask or 0)
    return m == 0 or m == CAL_MASK


class MagCalFlow(Flow):
    kind = "mag"

    def __init__(self, cal, retry: bool, autosave: bool, delay_s: float):
        super().__init__(cal)
        s = cal.settings
        self.session = MagCalSession(s.mag_samples, timeout_s=s.sample_timeout_s)
        self.retry, self.autosave, self.delay_s = retry, autosave, delay_s
        self.autosaved = False
        self._next_progress_s = self._next_report_s = 0.0
        self._t_start_s = self._t_result_s = 0.0
        self._last_status = MagCalStatus.NOT_STARTED

    # -- Flow ---------------------------------------------------------------------------------
    def start(self, now_s: float) -> None:
        self._t_start_s = now_s
        self.session.start(now_s, self.delay_s, self.retry)
        self.cal.narrator.started(self.kind)
        self.cal.text("Compass calibration started: rotate the vehicle through every orientation")
        self.cal.ask(CalPrompt(prompt.TUMBLE, kind=self.kind))
        self._progress(now_s)

    def on_sample(self, sample, now_s: float) -> None:
        if self.busy and isinstance(sample, MagSample):
            self.session.add_sample(sample, now_s)
            self._after(now_s)

    def tick(self, now_s: float) -> None:
        if self.busy:
            self.session.update(now_s)
            if now_s - self._t_start_s > self.cal.settings.mag_run_timeout_s and self.session.status.running:
                self.session.cancel()
                self._stop(f"not finished within {self.cal.settings.mag_run_timeout_s:.0f} s")
                return
            self._after(now_s)
        elif now_s - self._t_result_s > self.cal.settings.mag_report_timeout_s:
            self.end()
        elif now_s >= self._next_report_s:
            self._report(now_s)

    def cancel(self, now_s: float) -> None:
        self.session.cancel()
        self.cal.text("Compass calibration cancelled", M.MAV_SEVERITY_WARNING)
        self.cal.narrator.cancelled()
        self.end()

    # -- ACCEPT (42425) -------------------------------------------------------------------------
    def accept(self) -> int:
        """DO_ACCEPT_MAG_CAL for compass 0: saves a successful result once; reports stop."""
        status = self.session.status
        if self.busy:
            return M.MAV_RESULT_FAILED                      # still fitting: nothing to accept yet
        if status is not MagCalStatus.SUCCESS:
            self.end()
            return M.MAV_RESULT_FAILED                      # the fit failed (ArduPilot answers FAILED)
        if not self.autosaved and self._save() is not None:
            self.end()
            return M.MAV_RESULT_FAILED
        self.end()
        return M.MAV_RESULT_ACCEPTED

    # -- internals ----------------------------------------------------------------------------
    def _after(self, now_s: float) -> None:
        status = self.session.status
        if status is not self._last_status and status is MagCalStatus.RUNNING_STEP_TWO:
            self.cal.text("Compass calibration: step two")
        self._last_status = status
        if status is MagCalStatus.SUCCESS:
            self._result(now_s)
        elif status.failed:
            self._result(now_s)
        elif now_s >= self._next_progress_s:
            self._progress(now_s)

    def _result(self, now_s: float) -> None:
        self._progress(now_s)                               # a last PROGRESS (100 % on success)
        fit = self.session.report()
        self.busy, self._t_result_s = False, now_s
        if self.session.status is MagCalStatus.SUCCESS:
            refused = self._save() if self.autosave else None
            if refused:
                self.session.status = MagCalStatus.FAILED   # reported as FAILED; nothing written
                self._announce_failure(f"result out of range: {refused}")
            else:
                self.autosaved = self.autosave
                self.cal.text(f"Compass calibration successful: fitness {fit.fitness_mgauss:.1f} mgauss"
                              + ("" if self.autosave else "; accept it to save"))
                self.cal.narrator.done(self.kind)
        else:
            self._announce_failure(fit.message if fit else self.session.status.name)
        self._report(now_s)

    def _announce_failure(self, reason: str) -> None:
        self.cal.text(f"Compass calibration FAILED: {reason}", M.MAV_SEVERITY_CRITICAL)
        self.cal.narrator.failed(reason)

    def _stop(self, reason: str) -> None:
        self._announce_failure(reason)
        self.end()

    def _save(self) -> str | None:
        try:
            values = mag_values(self.session.result.to_model())
        except (CalibrationFailed, ValueError) as err:
            return str(err)
        return self.cal.apply(values)

    def _progress(self, now_s: float) -> None:
        p = self.session.progress()
        self.cal.service.broadcast(M.MAVLink_mag_cal_progress_message(
            COMPASS_ID, CAL_MASK, int(p.cal_status), p.attempt, min(100, p.completion_pct),
            list(p.completion_mask), *p.direction))
        self.cal.narrator.progress(p.completion_pct)
        self._next_progress_s = now_s + 1.0 / self.cal.settings.mag_progress_hz

    def _report(self, now_s: float) -> None:
        fit = self.session.report()
        if fit is None:
            return
        ofs, dia, odi = fit.ardupilot_offsets_mgauss, fit.diag, fit.offdiag
        orient = self.cal.service.registry.get_int("AHRS_ORIENT")
        self.cal.service.broadcast(M.MAVLink_mag_cal_report_message(
            COMPASS_ID, CAL_MASK, int(self.session.status), int(self.autosaved), _finite(fit.fitness_mgauss),
            *(_finite(v) for v in (*ofs, *dia, *odi)), 0.0, orient, orient, 1.0))
        self._next_report_s = now_s + 1.0 / self.cal.settings.mag_report_hz


def _finite(v: float) -> float:
    return float(v) if v == v and abs(v) != float("inf") else 0.0


def install(service, calibrator) -> None:
    def current() -> MagCalFlow | None:
        flow = calibrator.flow
        return flow if isinstance(flow, MagCalFlow) else None

    def on_start(req) -> int:
        if not _mask_ok(req.param(1)):
            calibrator.text("Compass calibration: no such compass (this unit has compass 0 only)",
                            M.MAV_SEVERITY_WARNING)
            return M.MAV_RESULT_FAILED
        if current() is None and not calibrator.make_room():
            return M.MAV_RESULT_TEMPORARILY_REJECTED          # another calibration runs (§6.g)
        if current() is not None:
            current().end()                                     # a new START restarts, as ArduPilot
        calibrator.begin(MagCalFlow(calibrator, bool(req.param(2, 0)), bool(req.param(3, 0)),
                                    max(0.0, req.param(4, 0.0) or 0.0)))
        return M.MAV_RESULT_ACCEPTED

    def on_accept(req) -> int:
        if not _mask_ok(req.param(1)):
            return M.MAV_RESULT_FAILED
        flow = current()
        result = M.MAV_RESULT_ACCEPTED if flow is None else flow.accept()
        calibrator.sync()
        return result

    def on_cancel(req) -> int:
        if not _mask_ok(req.param(1)):
            return M.MAV_RESULT_FAILED
        flow = current()
        if flow is not None:
            flow.cancel(calibrator.now_s())
            calibrator.sync()
        return M.MAV_RESULT_ACCEPTED

    service.register_command(M.MAV_CMD_DO_START_MAG_CAL, on_start)
    service.register_command(M.MAV_CMD_DO_ACCEPT_MAG_CAL, on_accept)
    service.register_command(M.MAV_CMD_DO_CANCEL_MAG_CAL, on_cancel)
