"""MAVProxy (from PyPI, the `test` extra) against the real service: it detects and targets the
unit, shows its attitude, and prints no complaint (reference/clients.md §3)."""
from __future__ import annotations

import os
import queue
import subprocess
import threading
import time

import pytest

from ahrs import frames, quat
from ahrs.sim.motion import Still

from .harness import running_unit

from .mavproxy_path import MAVPROXY
COMPLAINTS = ("Traceback", "Exception", "Error", "no link", "link 1 down", "fence breach", "unhealthy",
              "Failed", "timed out", "timeout")


class Console:
    """MAVProxy run headless with stdin/stdout on pipes (clients.md §3.1)."""

    def __init__(self, args: list[str], cwd: str):
        env = dict(os.environ, PYTHONUNBUFFERED="1")
        self.proc = subprocess.Popen([MAVPROXY, *args], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                     stderr=subprocess.STDOUT, text=True, env=env, cwd=cwd)
        self.lines: list[str] = []
        self._q: queue.Queue = queue.Queue()
        threading.Thread(target=self._pump, daemon=True).start()

    def _pump(self) -> None:
        for line in self.proc.stdout:
            self._q.put(line.rstrip("\n"))

    def wait_for(self, text: str, timeout_s: float = 20.0) -> str:
        deadline = time.monotonic() + timeout_s
        while (left := deadline - time.monotonic()) > 0:
            try:
                line = self._q.get(timeout=left)
            except queue.Empty:
                break
            self.lines.append(line)
            if text in line:
                return line
        raise AssertionError(f"MAVProxy never printed {text!r}; it printed:\n" + "\n".join(self.lines))

    def command(self, line: str) -> None:
        self.proc.stdin.write(line + "\n")
        self.proc.stdin.flush()

    def close(self) -> None:
        try:
            self.proc.stdin.close()              # EOF quits MAVProxy
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()


@pytest.mark.skipif(MAVPROXY is None, reason="MAVProxy is not installed (the README's test command installs it)")
def test_mavproxy_connects_shows_attitude_and_does_not_complain(tmp_path):
    q_body = quat.from_euler_zyx(0.0, 0.0, 1.0)                # yaw 57.3°
    with running_unit(["udpin:127.0.0.1:0"], motion=Still(quat.mul(q_body, quat.conj(frames.mounting(0))))) as unit:
        mp = Console([f"--master=udpout:127.0.0.1:{unit.link_port()}", "--no-state"], str(tmp_path))
        try:
            mp.wait_for("Detected vehicle 1:1")
            mp.wait_for("online system 1")
            mp.wait_for("AHRS converged")              # our STATUSTEXT, shown as "AP: ..."
            mp.command("status ATTITUDE")
            line = mp.wait_for("ATTITUDE {")
            yaw = float(line.split("yaw : ")[1].split(",")[0])
            assert yaw == pytest.approx(1.0, abs=0.05)
            mp.command("status VFR_HUD")
            assert "heading : 57" in mp.wait_for("VFR_HUD {")
            mp.command("status HEARTBEAT")
            mp.wait_for("HEARTBEAT {")
        finally:
            mp.close()
        while not mp._q.empty():
            mp.lines.append(mp._q.get())
    # Everything MAVProxy printed while connected; its own teardown ("Unloading module ...", where
    # its threads sometimes race at exit) says nothing about the unit.
    session = mp.lines
    for i, ln in enumerate(mp.lines):
        if ln.startswith("Unloading module"):
            session = mp.lines[:i]
            break
    complaints = [ln for ln in session if any(c in ln for c in COMPLAINTS)]
    assert not complaints, "\n".join(mp.lines)
