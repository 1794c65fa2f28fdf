"""LSM303DLM accelerometer and magnetometer (MinIMU-9 v1). Facts: reference/minimu9.md §2.

Accelerometer: little-endian int16 X, Y, Z holding a 12-bit value left-justified (§2.1), read from
0x28 with the auto-increment MSB. Magnetometer: big-endian, register order X, Z, Y (§2.2),
right-justified 12-bit; -4096 (0xF000) on an axis means overflow. No temperature sensor.
"""
from __future__ import annotations

import struct
from dataclasses import dataclass
from enum import IntEnum

from ..bus import I2CBus
from ..clock import Clock
from ..types import AccelSample, MagSample

AUTO_INCREMENT = 0x80
G_M_S2 = 9.80665
MAG_OVERFLOW = -4096


class AccelReg(IntEnum):
    CTRL_REG1_A = 0x20
    CTRL_REG2_A = 0x21
    CTRL_REG3_A = 0x22
    CTRL_REG4_A = 0x23
    CTRL_REG5_A = 0x24
    STATUS_REG_A = 0x27
    OUT_X_L_A = 0x28


class MagReg(IntEnum):
    CRA_REG_M = 0x00
    CRB_REG_M = 0x01
    MR_REG_M = 0x02
    OUT_X_H_M = 0x03
    SR_REG_M = 0x09
    IRA_REG_M = 0x0A
    WHO_AM_I_M = 0x0F


WHO_AM_I_M_DLM = 0x3C   # §1.2 (DLHC answers the same; DLH has no WHO_AM_I_M)

# CTRL_REG1_A DR bits (4:3) (§2.1).
ACCEL_ODR = {50: 0b00, 100: 0b01, 400: 0b10, 1000: 0b11}
# CTRL_REG4_A FS bits (5:4) and mg per 12-bit digit (§2.1).
ACCEL_FULL_SCALE = {2: (0b00, 1.0), 4: (0b01, 2.0), 8: (0b11, 3.9)}
# CRA_REG_M DO bits (4:2) (§2.2): 220 Hz = 0b111 on the DLM.
MAG_ODR = {0.75: 0b000, 1.5: 0b001, 3.0: 0b010, 7.5: 0b011, 15: 0b100, 30: 0b101, 75: 0b110, 220: 0b111}
# CRB_REG_M GN bits (7:5) and LSB/gauss for X,Y and Z on the DLM (§2.2 table).
MAG_GAIN = {1.3: (0b001, 1100, 980), 1.9: (0b010, 855, 760), 2.5: (0b011, 670, 600),
            4.0: (0b100, 450, 400), 4.7: (0b101, 400, 355), 5.6: (0b110, 330, 295),
            8.1: (0b111, 230, 205)}

ACCEL_STATUS_ZYXDA, ACCEL_STATUS_ZYXOR = 0x08, 0x80
MAG_SR_RDY = 0x01


@dataclass(frozen=True)
class AccelConfig:
    odr_hz: int = 400           # SPEC §1: normal mode, 400 Hz
    range_g: int = 2            # SPEC §1: ±2 g

    def registers(self) -> list[tuple[AccelReg, int]]:
        fs_code, _ = ACCEL_FULL_SCALE[self.range_g]
        # CTRL_REG4_A first, as Pololu does (§2.3); BDU=0 continuous update, BLE=0.
        return [(AccelReg.CTRL_REG4_A, fs_code << 4),
                (AccelReg.CTRL_REG2_A, 0x00), (AccelReg.CTRL_REG3_A, 0x00), (AccelReg.CTRL_REG5_A, 0x00),
                (AccelReg.CTRL_REG1_A, 0b001 << 5 | ACCEL_ODR[self.odr_hz] << 3 | 0x07)]  # PM=001, XYZ on

    @property
    def m_s2_per_lsb(self) -> float:
        """Per 16-bit register LSB: mg/digit ÷ 16 (left-justified 12 bits, §2.1)."""
        return ACCEL_FULL_SCALE[self.range_g][1] / 16.0 * 1e-3 * G_M_S2


@dataclass(frozen=True)
class MagConfig:
    odr_hz: float = 220         # SPEC §1 asks "200 Hz": the DLM's nearest rate is 220 Hz
    range_gauss: float = 5.6    # SPEC §1: ±5.6 gauss

    def registers(self) -> list[tuple[MagReg, int]]:
        gain_code = MAG_GAIN[self.range_gauss][0]
        return [(MagReg.CRA_REG_M, MAG_ODR[self.odr_hz] << 2),   # MS=00 normal measurement
                (MagReg.CRB_REG_M, gain_code << 5),
                (MagReg.MR_REG_M, 0x00)]                          # continuous conversion

    @property
    def gauss_per_lsb(self) -> tuple[float, float, float]:
        _, xy, z = MAG_GAIN[self.range_gauss]
        return (1.0 / xy, 1.0 / xy, 1.0 / z)


class Lsm303Accel:
    def __init__(self, bus: I2CBus, addr: int, clock: Clock, config: AccelConfig = AccelConfig()):
        if config.odr_hz not in ACCEL_ODR or config.range_g not in ACCEL_FULL_SCALE:
            raise ValueError(f"unsupported LSM303 accelerometer configuration {config}")
        self.bus, self.addr, self.clock, self.config = bus, addr, clock, config
        self._scale = config.m_s2_per_lsb

    def configure(self) -> None:
        for reg, value in self.config.registers():
            self.bus.write(self.addr, reg, bytes([value]))

    def read(self) -> AccelSample | None:
        data = self.bus.read(self.addr, AccelReg.STATUS_REG_A | AUTO_INCREMENT, 7)
        status = data[0]
        if not status & ACCEL_STATUS_ZYXDA:
            return None
        raw = struct.unpack_from("<3h", data, 1)
        # Left-justified: the arithmetic value of the word already carries the 12 bits × 16.
        s = self._scale
        return AccelSample(self.clock.now_s(), (raw[0] * s, raw[1] * s, raw[2] * s), raw,
                           overrun=bool(status & ACCEL_STATUS_ZYXOR))


class Lsm303Mag:
    def __init__(self, bus: I2CBus, addr: int, clock: Clock, config: MagConfig = MagConfig()):
        if config.odr_hz not in MAG_ODR or config.range_gauss not in MAG_GAIN:
            raise ValueError(f"unsupported LSM303 magnetometer configuration {config}")
        self.bus, self.addr, self.clock, self.config = bus, addr, clock, config
        self._scale = config.gauss_per_lsb

    def configure(self) -> None:
        for reg, value in self.config.registers():
            self.bus.write(self.addr, reg, bytes([value]))

    def read(self) -> MagSample | None:
        if not self.bus.read(self.addr, MagReg.SR_REG_M, 1)[0] & MAG_SR_RDY:
            return None
        # All six data bytes in one burst (SR LOCK, §2.2); the DLM increments without the MSB flag.
        x, z, y = struct.unpack(">3h", self.bus.read(self.addr, MagReg.OUT_X_H_M, 6))
        raw = (x, y, z)
        valid = MAG_OVERFLOW not in raw
        sx, sy, sz = self._scale
        return MagSample(self.clock.now_s(), (x * sx, y * sy, z * sz), raw, valid)
