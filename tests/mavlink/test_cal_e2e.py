"""Calibration end to end (issue 8): a real unit on the simulated board, real UDP, pymavlink as the
ground station, and the simulated operator following the unit's prompts. Afterwards the stored
parameters match the simulator's injected errors and the attitude/heading error against truth drops.

Wire sequences: mavlink/unit/calibration/*.py docstrings (reference/mavlink.md §6). Nothing sleeps: every
wait is a recv on real traffic with a deadline.
"""
from __future__ import annotations

import math
import time

import numpy as np
import pytest

from ahrs import frames, quat
from ahrs.sim.errors import ErrorModel
from ahrs.sim.motion import Still
from ahrs.sim.operator import ACCELCAL_POSES
from mavlink.unit.calibration import CalSettings
from mavlink.unit.compose import UnitOptions

from tests.support.unit import InLoop, collect, gcs_listening, gcs_port, mavutil, running_unit  # noqa: F401

M = mavutil.mavlink
# Short windows so the suite stays fast; the gyro keeps its 200 samples (0.01 °/s, SPEC §2.3).
FAST = CalSettings(level_samples=100, accel_pose_samples=100, still_timeout_s=3.0, mag_samples=150,
                   mag_report_timeout_s=5.0, result_repeat_s=2.0, pose_still_timeout_s=5.0)
POSE_NAMES = {1: "level", 2: "left", 3: "right", 4: "nosedown", 5: "noseup", 6: "back"}
TILTED = quat.from_euler_zyx(math.radians(20), math.radians(-15), math.radians(60))   # FRD body
SEED = 5
# The filter follows a new model quickly (it restarts on every new calibration result).
FAST_HEADING = {"AHRS_QF_TAU_MAG": 1.0, "AHRS_QF_TAU_ACC": 1.0}


def sensor_q(q_body):
    return quat.mul(q_body, quat.conj(frames.mounting(0)))


class Bench:
    """A unit, its ground station, and the operator holding the board."""

    def __init__(self, unit, gcs):
        self.unit, self.gcs = unit, gcs
        self.loop = InLoop(unit.service)
        self.op = unit.sim.operator()
        self.texts: list[str] = []

    @property
    def registry(self):
        return self.unit.service.registry

    def recv(self, types, timeout_s: float):
        m = self.gcs.recv_match(type=types + ["STATUSTEXT"], blocking=True, timeout=timeout_s)
        if m is not None and m.get_type() == "STATUSTEXT":
            self.texts.append(m.text)
            return m if "STATUSTEXT" in types else None
        return m

    def wait_clock(self, t_s: float, limit_s: float = 20.0) -> None:
        """Let the unit run until its clock reaches `t_s` (receiving its traffic meanwhile)."""
        deadline = time.monotonic() + limit_s
        while self.unit.clock.now_s() < t_s:
            assert time.monotonic() < deadline, "the unit's clock did not advance"
            self.recv(["HEARTBEAT"], 0.05)

    def do(self, action: str, *args, **kw) -> None:
        """An operator action (place/turn_level/tumble/hold), run in the loop; waits until done."""
        t_done = self.loop.call(lambda: getattr(self.op, action)(*args, **kw))
        self.wait_clock(t_done, limit_s=kw.get("duration_s", 5.0) + 20.0)

    def command(self, command: int, *params: float, target=(1, 1)) -> None:
        p = list(params) + [0.0] * (7 - len(params))
        self.gcs.mav.command_long_send(target[0], target[1], command, 0, *p)

    def ack(self, command: int, timeout_s: float = 30.0, final: bool = True):
        deadline = time.monotonic() + timeout_s
        while (left := deadline - time.monotonic()) > 0:
            m = self.recv(["COMMAND_ACK"], left)
            if m is not None and m.command == command and not (final and m.result == M.MAV_RESULT_IN_PROGRESS):
                return m
        raise AssertionError(f"no final COMMAND_ACK for {command} in {timeout_s} s; texts {self.texts[-5:]}")

    def statuses(self, count: int = 3) -> set[int]:
        return {m.system_status for m in collect(self.gcs, "HEARTBEAT", count, 30.0)}

    def attitude_error_deg(self, n: int = 10) -> tuple[float, float]:
        """Mean |tilt error| and |heading error| (deg) of the unit's ATTITUDE against the truth."""
        tilt, head = [], []
        for m in collect(self.gcs, "ATTITUDE", n, 5.0):
            q_true = frames.body_attitude(self.unit.sim.world.truth(self.unit.clock.now_s()).q_ned_sensor,
                                          frames.mounting(0))
            r, p, y = quat.to_euler_zyx(q_true)
            tilt.append(math.degrees(math.hypot(m.roll - r, m.pitch - p)))
            head.append(abs(math.degrees(math.remainder(m.yaw - y, 2 * math.pi))))
        return float(np.mean(tilt)), float(np.mean(head))


@pytest.fixture
def bench():
    from params.registry import Registry
    gcs = gcs_listening()
    with running_unit([f"udpout:127.0.0.1:{gcs_port(gcs)}"], motion=Still(sensor_q(TILTED)),
                      errors=ErrorModel.typical(SEED), seed=SEED, registry=Registry(),
                      options=UnitOptions(calibration=FAST)) as unit:
        collect(gcs, "HEARTBEAT", 1)
        yield Bench(unit, gcs)
    gcs.close()


# -- accelerometer, six poses --------------------------------------------------------------------
def run_accelcal(b: Bench, confirm: str, timeout_s: float = 60.0) -> int:
    """The six-pose dialogue as a GCS: place the board as asked, then confirm with `confirm`:
    "mavproxy" COMMAND_ACK(counter, 1), "qgc" COMMAND_ACK(0, 1), "mp" COMMAND_LONG(42429, k), or
    "mixed": the three in turn. Returns the final ACCELCAL_VEHICLE_POS (SUCCESS or FAILED)."""
    b.command(M.MAV_CMD_PREFLIGHT_CALIBRATION, 0, 0, 0, 0, 1)
    assert b.ack(M.MAV_CMD_PREFLIGHT_CALIBRATION).result == M.MAV_RESULT_ACCEPTED
    done: list[int] = []
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        m = b.recv(["COMMAND_LONG"], 1.0)
        if m is None or m.command != M.MAV_CMD_ACCELCAL_VEHICLE_POS:
            continue
        k = int(m.param1)
        if k in (M.ACCELCAL_VEHICLE_POS_SUCCESS, M.ACCELCAL_VEHICLE_POS_FAILED):
            return k
        if k in done:
            continue
        b.do("place", ACCELCAL_POSES[POSE_NAMES[k]], heading_deg=30.0 * k, duration_s=1.0, settle_s=0.3)
        done.append(k)
        form = ("mp", "qgc", "mavproxy")[len(done) % 3] if confirm == "mixed" else confirm
        if form == "mp":
            b.command(M.MAV_CMD_ACCELCAL_VEHICLE_POS, k, target=(0, 0))
            assert b.ack(M.MAV_CMD_ACCELCAL_VEHICLE_POS).result == M.MAV_RESULT_ACCEPTED
        else:
            b.gcs.mav.command_ack_send(len(done) if form == "mavproxy" else 0, 1)
    raise AssertionError(f"accelcal did not finish; texts {b.texts[-8:]}")


def accel_errors(registry, errors) -> dict[str, float]:
    """Largest deviations of the stored accel calibration from the injected truth."""
    e = errors.accel
    truth_m = np.asarray(e.misalignment) @ np.diag(e.scale)          # measured = T·f + bias
    from mavlink.unit.settings import accel_model
    model = accel_model(registry.values())
    m, b = np.asarray(model.matrix), np.asarray(model.offset_m_s2)
    # calibrated(measured(f)) should be f for every f: M·T = I and M·bias + b = 0
    offs = np.array([registry.get(f"INS_ACCOFFS_{a}") for a in "XYZ"])
    return {"matrix": float(np.abs(m @ truth_m - np.eye(3)).max()),
            "offset_m_s2": float(np.abs(offs - np.asarray(e.bias_m_s2)).max()),
            "residual_g": float(np.abs(m @ np.asarray(e.bias_m_s2) + b).max() / 9.80665)}


def test_accel_six_pose_recovers_injected_errors(bench):
    """Each confirmation form in turn: Mission Planner's 42429, QGC's ACK(0), MAVProxy's ACK(k)."""
    b, confirm = bench, "mixed"
    b.wait_clock(b.unit.clock.now_s() + 4.0)            # let the filter settle on the tilted board            # let the filter settle on the tilted board
    tilt_before, _ = b.attitude_error_deg()
    assert run_accelcal(b, confirm) == M.ACCELCAL_VEHICLE_POS_SUCCESS
    assert "Calibration successful" in b.texts
    assert any(t.startswith("Place vehicle level and press any key.") for t in b.texts)
    err = accel_errors(b.registry, b.unit.sim.world.errors)
    assert err["offset_m_s2"] < 0.01 and err["matrix"] < 2e-3 and err["residual_g"] < 1e-3, err
    b.do("place", sensor_q(TILTED), duration_s=1.0, settle_s=6.0)
    tilt_after, _ = b.attitude_error_deg()
    print(f"accel six-pose ({confirm}): {err}; tilt error {tilt_before:.2f}° -> {tilt_after:.2f}°")
    # The filter is still settling after six poses: < 0.5° on a quiet machine, 0.51° and 0.75° seen
    # at load 9-12 (the gain over the uncalibrated tilt is the point).
    assert tilt_after < 1.0 and tilt_after < tilt_before / 4


# -- compass, 3-D (DO_START_MAG_CAL) -------------------------------------------------------------

@pytest.fixture
def mag_bench():
    from params.registry import Registry
    gcs = gcs_listening()
    with running_unit([f"udpout:127.0.0.1:{gcs_port(gcs)}"], motion=Still(sensor_q(TILTED)),
                      errors=ErrorModel.typical(SEED), seed=SEED, registry=Registry(values=FAST_HEADING),
                      options=UnitOptions(calibration=FAST)) as unit:
        collect(gcs, "HEARTBEAT", 1)
        yield Bench(unit, gcs)
    gcs.close()


def mag_errors_mgauss(registry, errors) -> dict[str, float]:
    from mavlink.unit.settings import mag_model
    e = errors.mag
    ofs_truth = -1e3 * np.asarray(e.hard_iron_gauss)           # ArduPilot COMPASS_OFS = −hard iron
    ofs = np.array([registry.get(f"COMPASS_OFS_{a}") for a in "XYZ"])
    s = np.asarray(mag_model(registry.values()).soft_iron) @ np.asarray(e.soft_iron)
    s /= np.cbrt(np.linalg.det(s))                               # the fit keeps det(S) = 1
    return {"offset_mgauss": float(np.abs(ofs - ofs_truth).max()), "soft_iron": float(np.abs(s - np.eye(3)).max())}


def test_compass_3d_start_progress_report_accept(mag_bench):
    b = mag_bench
    b.wait_clock(b.unit.clock.now_s() + 3.0)
    _, heading_before = b.attitude_error_deg()
    b.command(M.MAV_CMD_DO_START_MAG_CAL, 0, 0, 1, 0, target=(1, 0))          # as MAVProxy `magcal start`
    assert b.ack(M.MAV_CMD_DO_START_MAG_CAL).result == M.MAV_RESULT_ACCEPTED
    t_done = b.loop.call(lambda: b.op.tumble(90.0, seed=SEED, peak_rate_dps=400.0))
    assert M.MAV_STATE_CALIBRATING in b.statuses(2)
    first, progress, report = None, [], None
    deadline = time.monotonic() + 90.0
    while report is None and time.monotonic() < deadline:
        m = b.recv(["MAG_CAL_PROGRESS", "MAG_CAL_REPORT"], 1.0)
        if m is None:
            continue
        first = first or m.get_type()
        if m.get_type() == "MAG_CAL_PROGRESS":
            progress.append(m)
        else:
            report = m
    assert first == "MAG_CAL_PROGRESS" and report is not None, b.texts[-5:]
    assert report.cal_status == M.MAG_CAL_SUCCESS and report.autosaved == 1, report
    assert {p.cal_status for p in progress} >= {M.MAG_CAL_RUNNING_STEP_ONE, M.MAG_CAL_RUNNING_STEP_TWO}
    assert progress[-1].completion_pct == 100 and report.fitness < 16.0
    assert (report.ofs_x, report.ofs_y, report.ofs_z) == pytest.approx(
        tuple(b.registry.get(f"COMPASS_OFS_{a}") for a in "XYZ"), abs=0.01)
    b.command(M.MAV_CMD_DO_ACCEPT_MAG_CAL, 1, target=(1, 1))                   # as MAVProxy does on REPORT
    assert b.ack(M.MAV_CMD_DO_ACCEPT_MAG_CAL).result == M.MAV_RESULT_ACCEPTED
    err = mag_errors_mgauss(b.registry, b.unit.sim.world.errors)
    assert err["offset_mgauss"] < 5.0 and err["soft_iron"] < 0.02, err
    b.loop.call(lambda: b.op.hold())
    b.do("place", sensor_q(TILTED), duration_s=1.0, settle_s=8.0)
    _, heading_after = b.attitude_error_deg()
    print(f"compass 3-D: {err}, fitness {report.fitness:.2f} mgauss; heading error "
          f"{heading_before:.2f}° -> {heading_after:.2f}°; tumble left {t_done - b.unit.clock.now_s():.0f} s")
    # 21° before; after: < 1° on a quiet machine, 1.25° seen once at load 12 after a 4 s settle.
    assert heading_after < 1.5 < 10.0 < heading_before
