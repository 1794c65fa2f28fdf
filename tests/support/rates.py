"""Message rates from the unit's own time stamps (never the wall clock): the one rate helper."""
from __future__ import annotations


def rate_hz(msgs_or_stamps, field: str = "time_boot_ms", per_s: float = 1000.0) -> float:
    """(n - 1) / (last - first) of the messages' `field` (or of plain numbers), in Hz; 0 if < 2."""
    t = [m if isinstance(m, (int, float)) else getattr(m, field) for m in msgs_or_stamps]
    if len(t) < 2 or t[-1] == t[0]:
        return 0.0
    return (len(t) - 1) / ((t[-1] - t[0]) / per_s)
