"""SimI2CBus: the simulator behind the same seam as SMBus2Bus (ahrs/bus.py).

An address with no device fails like a missing ACK on Linux: BusError with errno EREMOTEIO (121).
A device's `faults` (ahrs.sim.chip.ChipFaults) can make a transaction fail the same way, or with
ETIMEDOUT. Several addresses may map to one chip object.
"""
from __future__ import annotations

import errno
from typing import Protocol

from ..errors import BusError


class SimDevice(Protocol):
    def read(self, reg: int, length: int) -> bytes: ...

    def write(self, reg: int, data: bytes) -> None: ...


class SimI2CBus:
    def __init__(self, devices: dict[int, SimDevice], name: str = "sim"):
        self.devices = dict(devices)
        self.name = name
        self.transactions = 0

    def _device(self, addr: int, reg: int) -> SimDevice:
        dev = self.devices.get(addr)
        if dev is None:
            raise BusError(self.name, addr, reg & 0x7F, errno.EREMOTEIO)
        faults = getattr(dev, "faults", None)
        if faults is not None:
            err = faults.transaction_error()
            if err is not None:
                raise BusError(self.name, addr, reg & 0x7F, err)
        return dev

    def read(self, addr: int, reg: int, length: int) -> bytes:
        self.transactions += 1
        return self._device(addr, reg).read(reg, length)

    def write(self, addr: int, reg: int, data: bytes) -> None:
        self.transactions += 1
        self._device(addr, reg).write(reg, bytes(data))
