"""L3G-family gyroscopes (L3G4200D on MinIMU-9 v0/v1). Facts: reference/minimu9.md §3.

Output words are little-endian int16 X, Y, Z from OUT_X_L; multi-byte reads need the sub-address
MSB (0x80) set (§3.3). OUT_TEMP is about -1 LSB/°C with an uncalibrated offset (§3.3).
"""
from __future__ import annotations

import struct
from dataclasses import dataclass
from enum import IntEnum

from ..clock import Clock
from ..bus import I2CBus
from ..types import GyroSample

AUTO_INCREMENT = 0x80
DPS_TO_RAD_S = 0.017453292519943295


class Reg(IntEnum):
    WHO_AM_I = 0x0F
    CTRL_REG1 = 0x20
    CTRL_REG2 = 0x21
    CTRL_REG3 = 0x22
    CTRL_REG4 = 0x23
    CTRL_REG5 = 0x24
    OUT_TEMP = 0x26
    STATUS_REG = 0x27
    OUT_X_L = 0x28
    FIFO_CTRL_REG = 0x2E
    FIFO_SRC_REG = 0x2F


WHO_AM_I = {0xD3: "L3G4200D", 0xD4: "L3GD20", 0xD7: "L3GD20H"}   # §1.2

# Full scale: CTRL_REG4 FS bits (5:4) and sensitivity in mdps/digit (§3.1, §3.3).
FULL_SCALE = {250: (0b00, 8.75), 500: (0b01, 17.5), 2000: (0b10, 70.0)}
# Output data rate: CTRL_REG1 DR bits (7:6) (§3.1).
ODR = {100: 0b00, 200: 0b01, 400: 0b10, 800: 0b11}

STATUS_ZYXDA = 0x08   # new X, Y and Z data (§3.3)
STATUS_ZYXOR = 0x80   # new data overwrote unread data
TEMP_REF_C = 25.0     # OUT_TEMP ≈ 25 - raw °C (ST support, §3.3); relative only


@dataclass(frozen=True)
class L3gConfig:
    odr_hz: int = 100           # SPEC §1: 100 Hz
    range_dps: int = 2000       # SPEC §1: 2000 dps
    bandwidth_code: int = 0b00  # 12.5 Hz cut-off at 100 Hz ODR

    def registers(self) -> list[tuple[Reg, int]]:
        """(register, value) in write order: CTRL_REG4 before CTRL_REG1 (Pololu AHRS, §3.2)."""
        fs_code, _ = FULL_SCALE[self.range_dps]
        ctrl1 = ODR[self.odr_hz] << 6 | self.bandwidth_code << 4 | 0x08 | 0x07   # PD=1, Z/Y/X on
        return [(Reg.CTRL_REG2, 0x00), (Reg.CTRL_REG3, 0x00),
                (Reg.CTRL_REG4, fs_code << 4),               # BDU=0, BLE=0 (SPEC §1 continuous update)
                (Reg.CTRL_REG5, 0x00), (Reg.FIFO_CTRL_REG, 0x00),
                (Reg.CTRL_REG1, ctrl1)]

    @property
    def rad_s_per_lsb(self) -> float:
        return FULL_SCALE[self.range_dps][1] * 1e-3 * DPS_TO_RAD_S


class L3gGyro:
    """One L3G gyro on `bus` at `addr`; `read()` returns the new samples since the last call."""

    def __init__(self, bus: I2CBus, addr: int, clock: Clock, config: L3gConfig = L3gConfig()):
        if config.range_dps not in FULL_SCALE or config.odr_hz not in ODR:
            raise ValueError(f"unsupported L3G configuration {config}")
        self.bus, self.addr, self.clock, self.config = bus, addr, clock, config
        self._scale = config.rad_s_per_lsb

    def configure(self) -> None:
        for reg, value in self.config.registers():
            self.bus.write(self.addr, reg, bytes([value]))

    def read(self) -> list[GyroSample]:
        # One burst: OUT_TEMP, STATUS_REG, then X, Y, Z (§5.2 "status folded into the transaction").
        data = self.bus.read(self.addr, Reg.OUT_TEMP | AUTO_INCREMENT, 8)
        status = data[1]
        if not status & STATUS_ZYXDA:
            return []
        raw = struct.unpack_from("<3h", data, 2)
        temp_c = TEMP_REF_C - struct.unpack_from("b", data, 0)[0]
        s = self._scale
        return [GyroSample(self.clock.now_s(), (raw[0] * s, raw[1] * s, raw[2] * s), raw, temp_c,
                           overrun=bool(status & STATUS_ZYXOR))]
