"""Message streams: per-link intervals and due times, on a drift-free grid.

A message due at t is sent at the first service tick at or after t - tolerance, and its next due
time is t + interval (not now + interval), so rates hold exactly on average.
"""
from __future__ import annotations

import math


class Streams:
    def __init__(self, rates_hz: dict[str, float], now_s: float):
        self._interval: dict[str, float] = {}
        self._due: dict[str, float] = {}
        for name, hz in rates_hz.items():
            self.set_rate(name, hz, now_s)

    def set_rate(self, name: str, hz: float, now_s: float) -> None:
        if hz <= 0 or not math.isfinite(hz):
            self._interval.pop(name, None)
            self._due.pop(name, None)
            return
        interval = 1.0 / hz
        old = self._interval.get(name)
        self._interval[name] = interval
        if old is None:
            self._due[name] = now_s
        else:
            self._due[name] = min(self._due[name], now_s + interval)

    def interval_s(self, name: str) -> float | None:
        return self._interval.get(name)

    def due(self, now_s: float, tolerance_s: float = 0.0) -> list[str]:
        out = []
        for name, t in self._due.items():
            if now_s >= t - tolerance_s:
                out.append(name)
                nxt = t + self._interval[name]
                if nxt < now_s - self._interval[name]:     # fell far behind: skip, don't burst
                    nxt = now_s + self._interval[name]
                self._due[name] = nxt
        return out

    def next_due_s(self) -> float:
        return min(self._due.values(), default=math.inf)
