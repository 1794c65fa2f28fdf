"""The one MAVProxy console wrapper: mavproxy.py (from the running interpreter's environment) run
headless with stdin/stdout on pipes (reference clients.md §3.1; Enter is an empty line, EOF on
stdin quits). `expect(regex)` waits for the next console line that matches, with a deadline."""
from __future__ import annotations

import os
import queue
import re
import subprocess
import threading

from tests.support.needs import mavproxy_exe
from tests.support.recv import until


class MavProxy:
    def __init__(self, master: str, cwd, *args: str):
        env = {**os.environ, "PYTHONUNBUFFERED": "1"}
        self.proc = subprocess.Popen([mavproxy_exe(), f"--master={master}", "--no-state", *args],
                                     stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                     text=True, env=env, cwd=str(cwd))
        self._q: queue.Queue = queue.Queue()
        self.lines: list[str] = []             # every line read so far (by expect, or at close)
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        for line in self.proc.stdout:
            self._q.put(line.rstrip("\n"))

    def send(self, line: str) -> None:
        self.proc.stdin.write(line + "\n")
        self.proc.stdin.flush()

    def expect(self, pattern: str, timeout_s: float = 30.0) -> re.Match:
        """The next console line matching `pattern` (AssertionError, with the last lines, if none)."""
        regex = re.compile(pattern)

        def poll(left):
            try:
                line = self._q.get(timeout=min(left, 1.0))
            except queue.Empty:
                return None
            self.lines.append(line)
            return regex.search(line)
        return until(poll, timeout_s, lambda: f"MAVProxy printing /{pattern}/ (last lines: {self.lines[-15:]})")

    def expect_all(self, patterns: list[str], timeout_s: float = 30.0) -> None:
        """Every pattern printed from now on, in any order (a STATUSTEXT is rate-limited, an ACK is not)."""
        start = len(self.lines)
        missing = list(patterns)

        def poll(left):
            try:
                self.expect("", min(left, 1.0))
            except AssertionError:
                pass
            missing[:] = [p for p in missing if not any(re.search(p, ln) for ln in self.lines[start:])]
            return True if not missing else None
        until(poll, timeout_s, lambda: f"MAVProxy printing all of {missing} (last lines: {self.lines[-15:]})")

    def wait_for(self, text: str, timeout_s: float = 30.0) -> str:
        """The next line containing `text` literally."""
        return self.expect(re.escape(text), timeout_s).string

    def close(self) -> None:
        """Quit (EOF on stdin), and keep every line it printed in `lines`."""
        try:
            self.proc.stdin.close()
            self.proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait(timeout=5)
        self._reader.join(timeout=5)
        while not self._q.empty():
            self.lines.append(self._q.get())
