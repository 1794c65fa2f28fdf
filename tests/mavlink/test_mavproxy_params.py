"""MAVProxy (from PyPI) against a running unit: `param fetch`, `param show`, `param set` round trip.

MAVProxy runs headless with stdin/stdout on pipes (reference clients.md §3.1); with the default
standalone identity (compid 1, GENERIC) it auto-targets the unit (§3.2). Its automatic fetch tries
MAVLink FTP first; the unit's NAK makes it fall back at once instead of after ~11 s (§3.3), which
the timeouts below would not allow. All waits are on MAVProxy's output, with timeouts.
"""
from __future__ import annotations

import json
import os
import re
import subprocess
import threading
import time

import pytest

from mavlink.unit.compose import UnitOptions
from params.table import TABLE

from tests.mavlink.mavproxy_path import MAVPROXY
from .harness import running_unit

pytestmark = pytest.mark.skipif(MAVPROXY is None, reason="MAVProxy is not installed")
COUNT = len(TABLE)


class MavProxy:
    def __init__(self, port: int, cwd):
        env = dict(os.environ, PYTHONUNBUFFERED="1")
        self.proc = subprocess.Popen([MAVPROXY, f"--master=udpout:127.0.0.1:{port}", "--no-state"],
                                     stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                     env=env, cwd=cwd)
        self.text = ""
        self.pos = 0
        self.cond = threading.Condition()
        self.reader = threading.Thread(target=self._read, daemon=True)
        self.reader.start()

    def _read(self):
        while True:
            data = os.read(self.proc.stdout.fileno(), 4096)
            with self.cond:
                if not data:
                    self.cond.notify_all()
                    return
                self.text += data.decode("utf-8", "replace")
                self.cond.notify_all()

    def send(self, line: str) -> None:
        self.proc.stdin.write((line + "\n").encode())
        self.proc.stdin.flush()

    def expect(self, pattern: str, timeout_s: float) -> re.Match:
        """The next match of `pattern` in MAVProxy's output after the previous one."""
        regex = re.compile(pattern)
        deadline = time.monotonic() + timeout_s
        with self.cond:
            while True:
                m = regex.search(self.text, self.pos)
                if m:
                    self.pos = m.end()
                    return m
                left = deadline - time.monotonic()
                if left <= 0 or self.proc.poll() is not None:
                    raise AssertionError(f"MAVProxy did not print {pattern!r} in {timeout_s} s; "
                                         f"output:\n{self.text[-3000:]}")
                self.cond.wait(left)

    def close(self) -> None:
        try:
            self.proc.stdin.close()            # EOF on stdin quits MAVProxy (clients.md §3.1)
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait(timeout=5)
        self.proc.stdout.close()


def read_back(mp: MavProxy, name: str, wanted: float, tries: int = 10) -> bool:
    """`param fetch NAME` until the unit reports `wanted`: MAVProxy queues a set and sends it from
    its idle loop, so the first read may still come before it."""
    for _ in range(tries):
        mp.send(f"param fetch {name}")
        if float(mp.expect(rf"{name} = (\S+)", timeout_s=5).group(1)) == wanted:
            return True
    return False


def test_mavproxy_fetch_show_set_round_trip(tmp_path):
    with running_unit(["udpin:127.0.0.1:0"], options=UnitOptions(state_dir=str(tmp_path / "state"))) as unit:
        mp = MavProxy(unit.link_port(), tmp_path)
        try:
            # automatic fetch on connect: FTP refused, then the parameter protocol
            mp.expect(rf"Received {COUNT} parameters", timeout_s=10)
            mp.send("param fetch")
            mp.expect(r"Requested parameter list", timeout_s=5)
            mp.expect(rf"Received {COUNT} parameters", timeout_s=5)
            mp.send("param show SR_*")
            assert float(mp.expect(r"SR_ATTITUDE\s+(\S+)", timeout_s=5).group(1)) == 25.0
            mp.send("param show COMPASS_DIA_Y")
            assert float(mp.expect(r"COMPASS_DIA_Y\s+(\S+)", timeout_s=5).group(1)) == 1.0

            mp.send("param set SR_ATTITUDE 12")
            assert read_back(mp, "SR_ATTITUDE", 12.0)
            mp.send("param set AHRS_ORIENT 2")            # an integer setting, sent as REAL32 2.0
            assert read_back(mp, "AHRS_ORIENT", 2.0)
            stored = json.loads((tmp_path / "state" / "params.json").read_text())["params"]
            assert stored == {"SR_ATTITUDE": 12, "AHRS_ORIENT": 2}

            # a refused value: MAVProxy retries, then reports the value the unit kept
            mp.send("param set AHRS_CF_P1 5")
            m = mp.expect(r"Failed to set AHRS_CF_P1 to 5(?:\.0)? \(invalid returned value (\S+)\)", timeout_s=8)
            assert abs(float(m.group(1)) - 0.97) < 1e-6
            mp.send("param show AHRS_CF_P1")
            assert abs(float(mp.expect(r"AHRS_CF_P1\s+(\S+)", timeout_s=5).group(1)) - 0.97) < 1e-6
        finally:
            mp.close()
