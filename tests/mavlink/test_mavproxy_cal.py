"""Every calibration driven by a real MAVProxy (clients.md §3.1 headless: stdin/stdout pipes, Enter =
an empty line), with the simulated operator following what MAVProxy's console prints (issue 8).
A pymavlink listener on a second link watches the unit's clock and PARAM_VALUEs.

Commands as MAVProxy sends them (clients.md §3.4): `gyrocal` 241 p1=1; `ahrstrim` 241 p5=2 (`level`
only prints "no longer supported"); `accelcal` 241 p5=1 then COMMAND_ACK(counter, 1) per Enter;
`accelcalsimple` 241 p5=4; `magcal start` 42424 (0, 0, 1, 0) to S/0, auto-ACCEPT after the report.
"""
from __future__ import annotations

import math
import os
import queue
import re
import socket
import subprocess
import threading
import time

import numpy as np
import pytest

from ahrs.calibration.faces import POSE_WORDS
from ahrs.sim.errors import ErrorModel
from ahrs.sim.motion import Still
from ahrs.sim.operator import ACCELCAL_POSES
from mavlink.unit.compose import UnitOptions
from params.registry import Registry

from tests.mavlink.mavproxy_path import MAVPROXY
from .harness import collect, gcs_listening, gcs_port, running_unit
from .test_cal_e2e import (
    FAST, FAST_HEADING, POSE_NAMES, SEED, TILTED, Bench, accel_errors, mag_errors_mgauss, sensor_q
)

pytestmark = pytest.mark.skipif(MAVPROXY is None, reason="MAVProxy is not installed")
POSE_OF_WORDS = {words: int(pose) for pose, words in POSE_WORDS.items()}


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class MavProxy:
    """mavproxy.py on pipes; `expect(regex)` waits for a console line (no sleeping)."""

    def __init__(self, port: int, cwd):
        env = {**os.environ, "PYTHONUNBUFFERED": "1"}
        self.proc = subprocess.Popen([MAVPROXY, f"--master=udpin:127.0.0.1:{port}", "--no-state"],
                                     stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                     text=True, env=env, cwd=cwd)
        self.lines: queue.Queue = queue.Queue()
        self.log: list[str] = []
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        for line in self.proc.stdout:
            self.lines.put(line.rstrip("\n"))

    def send(self, line: str) -> None:
        self.proc.stdin.write(line + "\n")
        self.proc.stdin.flush()

    def expect(self, pattern: str, timeout_s: float = 20.0) -> re.Match:
        deadline = time.monotonic() + timeout_s
        while (left := deadline - time.monotonic()) > 0:
            try:
                line = self.lines.get(timeout=left)
            except queue.Empty:
                break
            self.log.append(line)
            m = re.search(pattern, line)
            if m:
                return m
        raise AssertionError(f"MAVProxy never printed /{pattern}/; last lines: {self.log[-12:]}")

    def expect_all(self, patterns: list[str], timeout_s: float = 20.0) -> None:
        """Every pattern printed, in any order (a STATUSTEXT is rate-limited, an ACK is not)."""
        deadline = time.monotonic() + timeout_s
        start = len(self.log)
        for pattern in patterns:
            if not any(re.search(pattern, line) for line in self.log[start:]):
                self.expect(pattern, max(0.1, deadline - time.monotonic()))

    def close(self) -> None:
        self.proc.stdin.close()                         # EOF quits MAVProxy (clients.md §3.1)
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait(timeout=5)


@pytest.fixture(scope="module")
def session(tmp_path_factory):
    """One unit (typical errors, tilted board) with MAVProxy and a pymavlink watcher on two links."""
    port, gcs = free_udp_port(), gcs_listening()
    with running_unit([f"udpout:127.0.0.1:{port}", f"udpout:127.0.0.1:{gcs_port(gcs)}"],
                      motion=Still(sensor_q(TILTED)), errors=ErrorModel.typical(SEED), seed=SEED,
                      registry=Registry(values=FAST_HEADING), options=UnitOptions(calibration=FAST)) as unit:
        collect(gcs, "HEARTBEAT", 1)
        mp = MavProxy(port, tmp_path_factory.mktemp("mavproxy"))
        try:
            mp.expect(r"online system 1", 20.0)
            yield Bench(unit, gcs), mp
        finally:
            mp.close()
            gcs.close()


def test_mavproxy_gyrocal(session):
    b, mp = session
    mp.send("gyrocal")
    mp.expect(r"Got COMMAND_ACK: PREFLIGHT_CALIBRATION: IN_PROGRESS", 5.0)
    mp.expect(r"Got COMMAND_ACK: PREFLIGHT_CALIBRATION: ACCEPTED", 15.0)
    truth = b.unit.sim.world.gyro_bias_rad_s(b.unit.clock.now_s())
    r0 = [b.registry.get(f"INS_GYROFFS_{a}") for a in "XYZ"]
    err = max(abs(math.degrees(x - t)) for x, t in zip(r0, truth))
    print(f"MAVProxy gyrocal: zero-rate error {err:.4f} °/s")
    assert err < 0.01


def test_mavproxy_accelcal(session):
    b, mp = session
    mp.send("accelcal")
    mp.expect(r"PREFLIGHT_CALIBRATION: ACCEPTED", 5.0)
    done = []
    while len(done) < 6:
        words = mp.expect(r"Place vehicle (.+) and press any key\.", 20.0).group(1)
        k = POSE_OF_WORDS[words]
        if k in done:
            continue
        b.do("place", ACCELCAL_POSES[POSE_NAMES[k]], heading_deg=25.0 * k, duration_s=1.0, settle_s=0.3)
        mp.send("")                                     # Enter: COMMAND_ACK(counter, 1)
        done.append(k)
    mp.expect(r"AP: Calibration successful", 20.0)
    assert done == [1, 2, 3, 4, 5, 6]
    err = accel_errors(b.registry, b.unit.sim.world.errors)
    b.do("place", sensor_q(TILTED), duration_s=1.0, settle_s=4.0)
    tilt, _ = b.attitude_error_deg()
    print(f"MAVProxy accelcal: {err}; tilt error after {tilt:.2f}°")
    assert err["offset_m_s2"] < 0.01 and err["residual_g"] < 1e-3, err
    assert tilt < 0.3


def test_mavproxy_level_and_ahrstrim(session):
    b, mp = session
    mp.send("level")
    mp.expect(r"level is no longer supported", 5.0)
    b.do("place", "z_up", heading_deg=10.0, duration_s=1.0, settle_s=0.3)
    mp.send("ahrstrim")
    mp.expect_all([r"AP: Trim OK: roll=", r"PREFLIGHT_CALIBRATION: ACCEPTED"], 15.0)
    trim = np.degrees([b.registry.get("AHRS_TRIM_X"), b.registry.get("AHRS_TRIM_Y")])
    print(f"MAVProxy ahrstrim on a level board after accelcal: AHRS_TRIM {trim.round(3)}°")
    assert np.abs(trim).max() < 0.1                     # the accel is calibrated and the board level


def test_mavproxy_accelcalsimple(session):
    b, mp = session
    mp.send("accelcalsimple")
    mp.expect_all([r"AP: Simple accelerometer calibration OK", r"PREFLIGHT_CALIBRATION: ACCEPTED"], 15.0)


def test_mavproxy_magcal(session):
    b, mp = session
    b.do("place", sensor_q(TILTED), duration_s=1.0, settle_s=3.0)
    _, heading_before = b.attitude_error_deg()
    mp.send("magcal start")
    mp.expect(r"DO_START_MAG_CAL: ACCEPTED", 5.0)
    b.loop.call(lambda: b.op.tumble(90.0, seed=SEED, peak_rate_dps=400.0))
    m = mp.expect(r"Calibration of compass 0 (SUCCESS|FAILED): fitness ([0-9.]+)", 90.0)
    assert m.group(1) == "SUCCESS"
    mp.expect(r"DO_ACCEPT_MAG_CAL: ACCEPTED", 5.0)       # MAVProxy's own ACCEPT after the report
    err = mag_errors_mgauss(b.registry, b.unit.sim.world.errors)
    b.loop.call(lambda: b.op.hold())
    b.do("place", sensor_q(TILTED), duration_s=1.0, settle_s=4.0)
    _, heading_after = b.attitude_error_deg()
    print(f"MAVProxy magcal: fitness {m.group(2)} mgauss, {err}; heading error "
          f"{heading_before:.2f}° -> {heading_after:.2f}°")
    assert err["offset_mgauss"] < 5.0 and heading_after < 1.0 < heading_before
