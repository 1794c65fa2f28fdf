"""What every simulated ST chip shares: a register file, auto-increment, time-based sampling.

A chip produces a new sample every 1/ODR seconds of the clock while powered; reading its output
registers clears data-ready, and a sample that replaces an unread one sets the overrun flag.
"""
from __future__ import annotations

import math

from ..clock import Clock


class SimChip:
    AUTO_INCREMENT_FLAG = 0x80     # ST's older chips: sub-address MSB requests auto-increment
    ALWAYS_INCREMENT = False       # the DLM magnetometer increments without the flag

    def __init__(self, clock: Clock, reset: dict[int, int]):
        self.clock = clock
        self._reset = dict(reset)
        self.regs = bytearray(256)
        for reg, value in reset.items():
            self.regs[reg] = value
        self._t_on_s: float | None = None
        self._last_k = -1
        self.ready = False
        self.overrun = False

    # -- subclass hooks ------------------------------------------------------------------------
    def odr_hz(self) -> float | None:
        """The output data rate the configuration selects, or None when powered down."""
        raise NotImplementedError

    def produce(self, t_s: float) -> None:
        """Write the sample for time `t_s` into the output registers."""
        raise NotImplementedError

    def is_output(self, reg: int) -> bool:
        raise NotImplementedError

    def on_write(self, reg: int) -> None:
        """Side effects of a configuration write (power state changes restart sampling)."""
        self._t_on_s = None

    # -- bus side -----------------------------------------------------------------------------
    def _refresh(self) -> None:
        odr = self.odr_hz()
        now = self.clock.now_s()
        if odr is None:
            self._t_on_s = None
            return
        if self._t_on_s is None:
            self._t_on_s, self._last_k = now, 0       # first sample one period after power-on
            return
        k = math.floor((now - self._t_on_s) * odr + 1e-9)
        if k > self._last_k:
            if self.ready or k - self._last_k > 1:
                self.overrun = True
            self._last_k = k
            self.produce(self._t_on_s + k / odr)
            self.ready = True

    def read(self, reg: int, length: int) -> bytes:
        inc = self.ALWAYS_INCREMENT or bool(reg & self.AUTO_INCREMENT_FLAG)
        addr = reg & 0x7F
        self._refresh()
        out = bytearray()
        touched_output = False
        for i in range(length):
            a = self.next_address(addr, i) if inc else addr
            out.append(self.read_register(a))
            touched_output |= self.is_output(a)
        if touched_output:
            self.ready = False
            self.overrun = False
        return bytes(out)

    def next_address(self, start: int, i: int) -> int:
        return (start + i) & 0x7F

    def read_register(self, reg: int) -> int:
        return self.regs[reg]

    def write(self, reg: int, data: bytes) -> None:
        inc = self.ALWAYS_INCREMENT or bool(reg & self.AUTO_INCREMENT_FLAG)
        addr = reg & 0x7F
        for i, value in enumerate(data):
            a = self.next_address(addr, i) if inc else addr
            if a in self.read_only:
                continue
            self.regs[a] = value
            self.on_write(a)

    read_only: frozenset[int] = frozenset()


def clamp_int16(x: float) -> int:
    return max(-32768, min(32767, int(round(x))))
