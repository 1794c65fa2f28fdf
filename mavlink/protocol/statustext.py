"""STATUSTEXT: chunking and a rate-limited outbox (reference/mavlink.md §2.6, §8.13).

- A text of at most 50 UTF-8 bytes is one message with id 0.
- A longer text gets a non-zero id and 50-byte chunks numbered from 0; if the last chunk is exactly
  50 bytes an empty terminating chunk follows, because MAVSDK only finishes a multi-chunk text on
  a chunk shorter than 50 [SDK-st] (MAVProxy ends on len != 50 or id 0 [MX-lnk]).
- Chunks never split a UTF-8 character.
- The outbox sends at most RATE_HZ messages a second ("buffered and rate limited (e.g. 10 Hz)"
  [XC]); when it overflows, the oldest queued texts go first and are counted in `dropped`.

Severity constants are MAV_SEVERITY_* (EMERGENCY 0 ... DEBUG 7).
"""
from __future__ import annotations

from collections import deque

from mavlink.protocol.codec import M

TEXT_BYTES = 50
RATE_HZ = 10.0
QUEUE_MAX = 64


def split_utf8(text: str, size: int = TEXT_BYTES) -> list[bytes]:
    """`text` as UTF-8 pieces of at most `size` bytes, cut between characters."""
    data = text.encode("utf-8")
    out, start = [], 0
    while start < len(data):
        end = min(start + size, len(data))
        while end < len(data) and end > start and (data[end] & 0xC0) == 0x80:
            end -= 1                      # do not cut inside a multi-byte character
        out.append(data[start:end])
        start = end
    return out or [b""]


def chunk_messages(severity: int, text: str, chunk_id: int) -> list:
    """The STATUSTEXT messages for one text; `chunk_id` (1..65535) is used only if it needs chunks."""
    pieces = split_utf8(text)
    if len(pieces) == 1:
        return [M.MAVLink_statustext_message(severity, pieces[0], 0, 0)]
    if len(pieces[-1]) == TEXT_BYTES:
        pieces.append(b"")                # terminating chunk (MAVSDK, §8.13)
    return [M.MAVLink_statustext_message(severity, p, chunk_id, seq) for seq, p in enumerate(pieces)]


class StatusTextOutbox:
    """Queue texts with `post(severity, text)`; `due(now_s)` hands out what may be sent now."""

    def __init__(self, rate_hz: float = RATE_HZ, queue_max: int = QUEUE_MAX):
        self._period_s = 1.0 / rate_hz
        self._queue: deque = deque()
        self._queue_max = queue_max
        self._next_s = float("-inf")
        self._chunk_id = 0
        self.dropped = 0

    def post(self, severity: int, text: str) -> None:
        if len(text.encode("utf-8")) > TEXT_BYTES:
            self._chunk_id = self._chunk_id % 65535 + 1
        for msg in chunk_messages(severity, text, self._chunk_id):
            if len(self._queue) >= self._queue_max:
                self._queue.popleft()
                self.dropped += 1
            self._queue.append(msg)

    def pending(self) -> int:
        return len(self._queue)

    def next_due_s(self) -> float:
        return self._next_s if self._queue else float("inf")

    def due(self, now_s: float) -> list:
        if not self._queue or now_s < self._next_s:
            return []
        self._next_s = now_s + self._period_s       # one message per period, never a burst
        return [self._queue.popleft()]
