"""Register-level LSM6DS33 and LSM6DSO (MinIMU-9 v5/v6; reference/minimu9.md §1.2, §4, §5.1).

Gyro (OUT 0x22–0x27) and accelerometer (0x28–0x2D) streams, OUT_TEMP 0x20/0x21, STATUS_REG 0x1E
(XLDA, GDA, TDA). Auto-increment is CTRL3_C.IF_INC (set at reset); the sub-address MSB is *not* a
flag, so 0x80|reg addresses a register that does not exist and reads 0 (§5.1 "must not be used on
LSM6"). No overrun flag outside the FIFO; the FIFO is not modelled (the driver does not use it).
"""
from __future__ import annotations

import struct

from enum import IntEnum

from ..clock import Clock
from .chip import SimChip, SimStream, quantise
from .world import G_M_S2, World


class Reg(IntEnum):
    """LSM6DS33 / LSM6DSO register map, the subset both share (§4; DocID 027925 §8, DS12140 §8)."""
    FIFO_CTRL1 = 0x06
    FIFO_CTRL2 = 0x07
    FIFO_CTRL3 = 0x08
    FIFO_CTRL4 = 0x09
    FIFO_CTRL5 = 0x0A
    WHO_AM_I = 0x0F
    CTRL1_XL = 0x10
    CTRL2_G = 0x11
    CTRL3_C = 0x12
    CTRL9_XL = 0x18
    CTRL10_C = 0x19
    STATUS_REG = 0x1E
    OUT_TEMP_L = 0x20
    OUTX_L_G = 0x22                     # .. 0x27
    OUTX_L_XL = 0x28                    # .. 0x2D


# ODR code (bits 7:4 of CTRL1_XL / CTRL2_G) → Hz (datasheets; §4 fixes 0100 = 104 Hz, 1000 = 1.66 kHz).
_ODR_HZ = {"LSM6DS33": {0b0001: 12.5, 0b0010: 26.0, 0b0011: 52.0, 0b0100: 104.0, 0b0101: 208.0,
                        0b0110: 416.0, 0b0111: 833.0, 0b1000: 1660.0},
           "LSM6DSO": {0b0001: 12.5, 0b0010: 26.0, 0b0011: 52.0, 0b0100: 104.0, 0b0101: 208.0,
                       0b0110: 417.0, 0b0111: 833.0, 0b1000: 1667.0}}
CTRL3_C_IF_INC = 0x04                   # CTRL3_C bit 2, set at reset (datasheet)
CTRL3_C_BDU = 0x40                      # CTRL3_C bit 6
STATUS_XLDA, STATUS_GDA, STATUS_TDA = 0x01, 0x02, 0x04
# OUT_TEMP: 0 LSB at 25 °C; 16 LSB/°C (LSM6DS33), 256 LSB/°C (LSM6DSO) (datasheets Table 4).
TEMP_ZERO_C = 25.0
_TEMP_LSB_PER_C = {"LSM6DS33": 16.0, "LSM6DSO": 256.0}
# CTRL1_XL FS_XL (bits 3:2) → mg/LSB: 00 ±2 g, 01 ±16 g, 10 ±4 g, 11 ±8 g (datasheet Table 3;
# §4: 0.061 at 2 g, 0.244 at 8 g).
_ACCEL_FS_MG = {0b00: 0.061, 0b01: 0.488, 0b10: 0.122, 0b11: 0.244}
DEG = 0.017453292519943295
_GYRO_MDPS = {0b00: 8.75, 0b01: 17.5, 0b10: 35.0, 0b11: 70.0}


class SimLsm6(SimChip):
    CHIP = "LSM6DS33"
    WHO_AM_I = 0x69

    def __init__(self, clock: Clock, world: World, seed: int = 0):
        super().__init__(clock, {Reg.WHO_AM_I: self.WHO_AM_I, Reg.CTRL3_C: CTRL3_C_IF_INC,
                                 Reg.CTRL9_XL: 0x38, Reg.CTRL10_C: 0x38}, seed)
        self.world = world
        self.read_only = frozenset({Reg.WHO_AM_I, *range(0x1B, 0x2E)})
        self._odr = _ODR_HZ[self.CHIP]
        pack = lambda c: struct.pack("<3h", *c)   # noqa: E731
        self.gyro = SimStream("gyro", Reg.OUTX_L_G, self._gyro_odr, self._gyro_sample, pack, lambda: 32767,
                              on_sample=self._temperature)
        self.accel = SimStream("accel", Reg.OUTX_L_XL, self._accel_odr, self._accel_sample, pack, lambda: 32767)
        self.streams = [self.gyro, self.accel]

    def sub_address(self, reg: int) -> tuple[int, bool]:
        return reg, bool(self.regs[Reg.CTRL3_C] & CTRL3_C_IF_INC)

    def next_address(self, reg: int) -> int:
        return reg + 1

    def _gyro_odr(self) -> float | None:
        return self._odr.get(self.regs[Reg.CTRL2_G] >> 4)

    def _accel_odr(self) -> float | None:
        return self._odr.get(self.regs[Reg.CTRL1_XL] >> 4)

    def _gyro_sample(self, t_s: float):
        c2 = self.regs[Reg.CTRL2_G]
        mdps = 4.375 if c2 & 0x02 else _GYRO_MDPS[(c2 >> 2) & 0x3]       # FS_125
        return quantise(self.world.gyro_rad_s(t_s), mdps * 1e-3 * DEG, -32768, 32767)

    def _accel_sample(self, t_s: float):
        mg = _ACCEL_FS_MG[(self.regs[Reg.CTRL1_XL] >> 2) & 0x3]
        return quantise(self.world.accel_m_s2(t_s), mg * 1e-3 * G_M_S2, -32768, 32767)

    def _temperature(self, t_s: float) -> None:
        raw = int(round((self.world.temperature_at(t_s) - TEMP_ZERO_C) * _TEMP_LSB_PER_C[self.CHIP]))
        struct.pack_into("<h", self.regs, Reg.OUT_TEMP_L, max(-32768, min(32767, raw)))

    def status(self, reg: int) -> int | None:
        if reg == Reg.STATUS_REG:
            g, a = self.gyro.ready, self.accel.ready
            return (STATUS_XLDA if a else 0) | (STATUS_GDA if g else 0) | (STATUS_TDA if g else 0)
        if reg >= 0x80:
            return 0x00                                   # no register there
        return None


class SimLsm6ds33(SimLsm6):
    CHIP, WHO_AM_I = "LSM6DS33", 0x69


class SimLsm6dso(SimLsm6):
    CHIP, WHO_AM_I = "LSM6DSO", 0x6C
