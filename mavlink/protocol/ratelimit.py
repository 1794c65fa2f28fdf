"""Rate limits for what hostile input can make us say: log lines and STATUSTEXTs (issue 17).

`Limiter(now_s)`: per key, at most `burst` events at once, refilled at one per `period_s`
(a token bucket). `allow(key)` returns None when the event must be held back, else the number
held back since the last one allowed (0 usually), so the line can say "(12 more like this)".
The number of keys is bounded: keys are a few fixed strings, never peer addresses.
"""
from __future__ import annotations

from typing import Callable, Hashable

BURST = 10
PERIOD_S = 1.0
MAX_KEYS = 64


class Limiter:
    def __init__(self, now_s: Callable[[], float], burst: int = BURST, period_s: float = PERIOD_S):
        self.now_s, self.burst, self.period_s = now_s, burst, period_s
        self._state: dict[Hashable, list[float]] = {}     # key -> [tokens, last refill s, held back]
        self.held_back = 0

    def allow(self, key: Hashable) -> int | None:
        now = self.now_s()
        st = self._state.get(key)
        if st is None:
            if len(self._state) >= MAX_KEYS:
                self._state.pop(next(iter(self._state)))
            st = self._state[key] = [float(self.burst), now, 0.0]
        st[0] = min(float(self.burst), st[0] + (now - st[1]) / self.period_s)
        st[1] = now
        if st[0] < 1.0:
            st[2] += 1
            self.held_back += 1
            return None
        st[0] -= 1.0
        held, st[2] = int(st[2]), 0.0
        return held


def suffix(held: int) -> str:
    """' (N more held back)' for a log line, '' when none were."""
    return f" ({held} more held back)" if held else ""
