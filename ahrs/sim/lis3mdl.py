"""Register-level LIS3MDL (MinIMU-9 v5/v6; reference/minimu9.md §1.2, §4 and ahrs/drivers/lis3mdl.py).

WHO_AM_I 0x3D; reset CTRL_REG1 0x10, CTRL_REG3 0x03 (power-down) (datasheet); little-endian X, Y,
Z at 0x28; sub-address MSB auto-increment, and a burst through OUT_Z_H wraps back to OUT_X_L
(PX4 #12514), so TEMP_OUT is only readable by starting there.
"""
from __future__ import annotations

import struct

from ..clock import Clock
from ..drivers.lis3mdl import FULL_SCALE, MODE_CODE, ODR, STATUS_ZYXDA, STATUS_ZYXOR, WHO_AM_I, Reg
from .chip import SimChip, SimStream, quantise
from .world import World

_SLOW_ODR = {do: hz for hz, (do, fast, _) in ODR.items() if not fast}
_FAST_ODR = {MODE_CODE[mode]: hz for hz, (_, fast, mode) in ODR.items() if fast}
_LSB_PER_GAUSS = {code: lsb for code, lsb in FULL_SCALE.values()}


class SimLis3mdl(SimChip):
    CHIP = "LIS3MDL"

    def __init__(self, clock: Clock, world: World, seed: int = 0):
        super().__init__(clock, {Reg.WHO_AM_I: WHO_AM_I, Reg.CTRL_REG1: 0x10, Reg.CTRL_REG3: 0x03}, seed)
        self.world = world
        self.read_only = frozenset({Reg.WHO_AM_I, *range(0x27, 0x30)})
        self.mag = SimStream("mag", Reg.OUT_X_L, self.odr_hz, self._sample, lambda c: struct.pack("<3h", *c),
                             lambda: 32767, on_sample=self._temperature)
        self.streams = [self.mag]

    def odr_hz(self) -> float | None:
        if self.regs[Reg.CTRL_REG3] & 0x03 != 0b00:      # single conversion or power-down
            return None
        c1 = self.regs[Reg.CTRL_REG1]
        if c1 & 0x02:                                     # FAST_ODR: rate set by the X/Y mode
            return float(_FAST_ODR[(c1 >> 5) & 0x3])
        return float(_SLOW_ODR[(c1 >> 2) & 0x7])

    def _sample(self, t_s: float):
        lsb = 1.0 / _LSB_PER_GAUSS[(self.regs[Reg.CTRL_REG2] >> 5) & 0x3]
        return quantise(self.world.mag_gauss(t_s), lsb, -32768, 32767)

    def _temperature(self, t_s: float) -> None:
        raw = int(round((self.world.temperature_at(t_s) - 25.0) * 8.0))   # 8 LSB/°C (datasheet)
        struct.pack_into("<h", self.regs, Reg.TEMP_OUT_L, raw)

    def next_address(self, reg: int) -> int:
        return Reg.OUT_X_L if reg == 0x2D else (reg + 1) & 0x7F

    def status(self, reg: int) -> int | None:
        if reg == Reg.STATUS_REG:
            s = self.mag
            return (STATUS_ZYXDA | 0x07 if s.ready else 0) | (STATUS_ZYXOR | 0x70 if s.overrun else 0)
        return None
