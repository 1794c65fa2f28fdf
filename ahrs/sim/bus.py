"""SimI2CBus: the simulator behind the same seam as SMBus2Bus (ahrs/bus.py).

An address with no device fails like a missing ACK on Linux: BusError with errno EREMOTEIO (121).
A device's `faults` (ahrs.sim.chip.ChipFaults) can make a transaction fail the same way, or with
ETIMEDOUT. Several addresses may map to one chip object.

With `bit_rate_hz` and a clock that can be advanced (a FakeClock), a transaction takes the time
the wire does: 9 clocks per byte (8 bits and the ACK; UM10204 §3.1), the address/register bytes
before the device is read or written, the data bytes after, so a sample can arrive between a
driver's status read and its data burst as on a real bus (100 kHz standard mode, 400 kHz fast).
"""
from __future__ import annotations

import errno
from typing import Protocol

from ..errors import BusError


class SimDevice(Protocol):
    def read(self, reg: int, length: int) -> bytes: ...

    def write(self, reg: int, data: bytes) -> None: ...


class SimI2CBus:
    def __init__(self, devices: dict[int, SimDevice], name: str = "sim", clock=None, bit_rate_hz: float = 0.0):
        self.devices = dict(devices)
        self.name = name
        self.transactions = 0
        advance = getattr(clock, "advance", None)
        self._byte_s = 9.0 / bit_rate_hz if bit_rate_hz > 0 and advance is not None else 0.0
        self._advance = advance

    def _wire(self, n_bytes: int) -> None:
        if self._byte_s:
            self._advance(n_bytes * self._byte_s)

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
        self._wire(3)                                # address+W, register, repeated start address+R
        data = self._device(addr, reg).read(reg, length)
        self._wire(length)
        return data

    def write(self, addr: int, reg: int, data: bytes) -> None:
        self.transactions += 1
        self._wire(2)                                # address+W, register
        self._device(addr, reg).write(reg, bytes(data))
        self._wire(len(data))
