"""Waiting for a MAVLink message with a deadline: the one loop every loopback test needs."""
from __future__ import annotations

import time
from typing import Callable


def wait_message(conn, msg_type: str, condition: Callable | None = None, timeout_s: float = 10.0):
    """The next `msg_type` message on pymavlink connection `conn` for which `condition(msg)` is
    true (None: any); AssertionError naming the last one seen if none comes within `timeout_s`.

    Like pymavlink's recv_match it drops the messages of other types that arrive meanwhile: wait
    first for what is said once (a STATUSTEXT), then for what repeats (SYS_STATUS)."""
    deadline = time.monotonic() + timeout_s
    last = None
    while (left := deadline - time.monotonic()) > 0:
        msg = conn.recv_match(type=msg_type, blocking=True, timeout=min(left, 1.0))
        if msg is None:
            continue
        if condition is None or condition(msg):
            return msg
        last = msg
    seen = f"; the last {msg_type} was {last}" if last is not None else f"; no {msg_type} arrived at all"
    raise AssertionError(f"no matching {msg_type} within {timeout_s} s{seen}")
