"""Every wait in the suite has a deadline. `until` is the one loop: it polls with the time left
until the poll returns something, and fails the test with `what` when the deadline passes.
Deadlines are generous (they bound a failure, they do not measure speed), so a loaded machine
only makes a passing test slower, never failing."""
from __future__ import annotations

import time
from typing import Callable, TypeVar

T = TypeVar("T")


def until(poll: Callable[[float], T | None], timeout_s: float, what: str | Callable[[], str] = "the awaited event"):
    """Call `poll(seconds_left)` until it returns something other than None; AssertionError after
    `timeout_s` of wall time. `poll` must itself block at most `seconds_left` (or return at once)."""
    deadline = time.monotonic() + timeout_s
    while (left := deadline - time.monotonic()) > 0:
        got = poll(left)
        if got is not None:
            return got
    raise AssertionError(f"{what() if callable(what) else what} did not happen within {timeout_s} s")


def recv_match_until(conn, timeout_s: float = 30.0, what: str | None = None, **match):
    """The next message from pymavlink `conn` matching `match` (recv_match's keywords, plus
    `condition=` a callable on the message)."""
    cond = match.pop("condition", None)

    def poll(left):
        m = conn.recv_match(blocking=True, timeout=min(left, 1.0), **match)
        return m if m is not None and (cond is None or cond(m)) else None
    return until(poll, timeout_s, what or f"a message matching {match}")


def collect(conn, msg_type: str, count: int, timeout_s: float = 30.0) -> list:
    """The next `count` messages of `msg_type` (fails the test if they do not come in time)."""
    out: list = []

    def poll(left):
        m = conn.recv_match(type=msg_type, blocking=True, timeout=min(left, 1.0))
        if m is not None:
            out.append(m)
        return out if len(out) >= count else None
    return until(poll, timeout_s, lambda: f"{count} {msg_type} messages (only {len(out)} came)")


def wait_ack(conn, command: int, timeout_s: float = 30.0):
    """The next COMMAND_ACK for `command`."""
    return recv_match_until(conn, timeout_s, f"a COMMAND_ACK for command {command}", type="COMMAND_ACK",
                            condition=lambda m: m.command == command)
