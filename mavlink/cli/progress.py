"""Progress of long work (replaying a long log, collecting calibration samples) on a terminal.

Only a terminal gets the percentage line (rewritten in place with \\r); a pipe or a log file gets
nothing, so output captured by scripts and the journal stays clean.
"""
from __future__ import annotations

from typing import TextIO


class Progress:
    def __init__(self, label: str, stream: TextIO, enabled: bool | None = None):
        self.label, self.stream = label, stream
        self.enabled = stream.isatty() if enabled is None else enabled
        self._shown = -1

    def update(self, done: int, total: int) -> None:
        """`done` of `total` units finished; redraws when the whole percentage changes."""
        if not self.enabled or total <= 0:
            return
        pct = min(100, int(100 * done / total))
        if pct != self._shown:
            self._shown = pct
            self.stream.write(f"\r{self.label}: {pct:3d}%")
            self.stream.flush()

    def done(self) -> None:
        if self.enabled and self._shown >= 0:
            self.stream.write("\n")
            self.stream.flush()
