"""Register-level LSM303D (MinIMU-9 v3; reference/minimu9.md §1.2, §4 and ahrs/drivers/lsm303d.py).

One slave with two streams: accelerometer (STATUS_A 0x27, OUT 0x28–0x2D) and magnetometer
(STATUS_M 0x07, OUT 0x08–0x0D), both 16-bit little-endian X, Y, Z, sub-address MSB auto-increment.
WHO_AM_I 0x49. Reset: CTRL1 0x07 (accel power-down), CTRL5 0x18, CTRL6 0x20 (±4 G), CTRL7 0x02
(mag power-down) (datasheet).
"""
from __future__ import annotations

import struct

from ..clock import Clock
from ..drivers.lsm303d import (ACCEL_FULL_SCALE, ACCEL_ODR, G_M_S2, MAG_FULL_SCALE, MAG_ODR, STATUS_ZYXDA,
                               STATUS_ZYXOR, WHO_AM_I, Reg)
from .chip import SimChip, SimStream, quantise
from .world import World

_AODR = {code: float(hz) for hz, code in ACCEL_ODR.items()}
_MODR = {code: float(hz) for hz, code in MAG_ODR.items()}
_AFS = {code: mg for code, mg in ACCEL_FULL_SCALE.values()}
_MFS = {code: mgauss for code, mgauss in MAG_FULL_SCALE.values()}


class SimLsm303D(SimChip):
    CHIP = "LSM303D"

    def __init__(self, clock: Clock, world: World, seed: int = 0):
        super().__init__(clock, {Reg.WHO_AM_I: WHO_AM_I, Reg.CTRL1: 0x07, Reg.CTRL5: 0x18,
                                 Reg.CTRL6: 0x20, Reg.CTRL7: 0x02}, seed)
        self.world = world
        self.read_only = frozenset({Reg.WHO_AM_I, *range(0x05, 0x0E), *range(0x27, 0x2E), Reg.FIFO_SRC})
        pack = lambda c: struct.pack("<3h", *c)   # noqa: E731
        self.accel = SimStream("accel", Reg.OUT_X_L_A, self._accel_odr, self._accel_sample, pack, lambda: 32767)
        self.mag = SimStream("mag", Reg.OUT_X_L_M, self._mag_odr, self._mag_sample, pack, lambda: 32767)
        self.streams = [self.accel, self.mag]

    def _accel_odr(self) -> float | None:
        c1 = self.regs[Reg.CTRL1]
        return _AODR.get(c1 >> 4) if c1 & 0x07 else None

    def _mag_odr(self) -> float | None:
        if self.regs[Reg.CTRL7] & 0x03 != 0b00:          # single or power-down
            return None
        return _MODR.get((self.regs[Reg.CTRL5] >> 2) & 0x7)

    def _accel_sample(self, t_s: float):
        mg = _AFS.get((self.regs[Reg.CTRL2] >> 3) & 0x7, 0.061)
        return quantise(self.world.accel_m_s2(t_s), mg * 1e-3 * G_M_S2, -32768, 32767)

    def _mag_sample(self, t_s: float):
        mgauss = _MFS[(self.regs[Reg.CTRL6] >> 5) & 0x3]
        return quantise(self.world.mag_gauss(t_s), mgauss * 1e-3, -32768, 32767)

    def status(self, reg: int) -> int | None:
        for s, at in ((self.accel, Reg.STATUS_A), (self.mag, Reg.STATUS_M)):
            if reg == at:
                return (STATUS_ZYXDA | 0x07 if s.ready else 0) | (STATUS_ZYXOR | 0x70 if s.overrun else 0)
        return None
