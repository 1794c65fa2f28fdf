"""The project's sensor-side errors (python-can style: one small tree, causes chained)."""
from __future__ import annotations

import errno as _errno
import os


class AhrsError(Exception):
    """Base of every error raised by `ahrs`."""


class BusError(AhrsError):
    """An I2C transaction failed: names the bus, the 7-bit address and the register (`addr`
    None: the bus itself failed, e.g. it cannot be opened; no address is involved)."""

    def __init__(self, bus: str, addr: int | None, reg: int | None, errno: int | None = None, detail: str = ""):
        self.bus, self.addr, self.reg, self.errno = bus, addr, reg, errno
        where = bus if addr is None else f"{bus} address 0x{addr:02X}"
        where += f" register 0x{reg:02X}" if reg is not None else ""
        why = detail or (os.strerror(errno) if errno else "transaction failed")
        hint = " (no ACK: check wiring, power and the bus number)" if errno == _errno.EREMOTEIO else ""
        super().__init__(f"I2C error on {where}: {why}{hint}")


class SensorNotFound(AhrsError):
    """Detection found no usable MinIMU-9 (the message says which bus and addresses were tried)."""


class CalibrationFailed(AhrsError):
    """A calibration could not produce a trustworthy result; `status` says why."""

    def __init__(self, status: str, message: str):
        self.status = status
        super().__init__(message)
