"""The I2C bus seam: the protocol every driver talks through, and the smbus2 adapter.

`reg` is the sub-address byte exactly as sent on the wire, auto-increment flag included (0x80 on
ST's older chips, reference/minimu9.md §5.1). This is the only module that imports smbus2.
"""
from __future__ import annotations

import errno
from typing import Protocol

from .errors import BusError


class I2CBus(Protocol):
    name: str

    def read(self, addr: int, reg: int, length: int) -> bytes:
        """Write `reg`, repeated start, read `length` bytes. Raises BusError."""
        ...

    def write(self, addr: int, reg: int, data: bytes) -> None:
        """Write `reg` followed by `data` in one transaction. Raises BusError."""
        ...


class SMBus2Bus:
    """A Linux /dev/i2c-N through smbus2, using I2C_RDWR (repeated start, no 32-byte limit)."""

    def __init__(self, path: str):
        try:
            import smbus2
        except ImportError as err:  # pragma: no cover - smbus2 is a runtime dependency
            raise BusError(path, None, None, detail="smbus2 is not installed") from err
        self._msg = smbus2.i2c_msg
        self.name = path
        try:
            self._bus = smbus2.SMBus(path)
        except OSError as err:
            hint = ""
            if err.errno == errno.ENOENT:
                hint = " (no such bus: enable I2C, e.g. `sudo raspi-config` → Interface Options → I2C)"
            elif err.errno == errno.EACCES:
                hint = " (permission denied: add yourself to the i2c group)"
            raise BusError(path, None, None, err.errno, f"cannot open: {err.strerror}{hint}") from err

    def read(self, addr: int, reg: int, length: int) -> bytes:
        w, r = self._msg.write(addr, [reg]), self._msg.read(addr, length)
        try:
            self._bus.i2c_rdwr(w, r)
        except OSError as err:
            raise BusError(self.name, addr, reg & 0x7F, err.errno) from err
        return bytes(r)

    def write(self, addr: int, reg: int, data: bytes) -> None:
        try:
            self._bus.i2c_rdwr(self._msg.write(addr, [reg, *data]))
        except OSError as err:
            raise BusError(self.name, addr, reg & 0x7F, err.errno) from err

    def close(self) -> None:
        self._bus.close()
