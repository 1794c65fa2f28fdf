"""Register-level L3G4200D (reference/minimu9.md §3): WHO_AM_I 0xD3, power-down at reset
(CTRL_REG1 = 0x07), ODR/FS from CTRL_REG1/CTRL_REG4, little-endian output, MSB auto-increment."""
from __future__ import annotations

import struct

from ..clock import Clock
from ..drivers.l3g import FULL_SCALE, ODR, STATUS_ZYXDA, STATUS_ZYXOR, TEMP_REF_C, Reg
from .chip import SimChip, clamp_int16
from .world import World

_ODR_BY_CODE = {code: hz for hz, code in ODR.items()}
_MDPS_BY_CODE = {code: mdps for code, mdps in FULL_SCALE.values()}
_MDPS_BY_CODE[0b11] = 70.0                       # FS=11 also selects 2000 dps
DEG = 0.017453292519943295


class SimL3G4200D(SimChip):
    WHO_AM_I = 0xD3

    def __init__(self, clock: Clock, world: World):
        super().__init__(clock, {Reg.WHO_AM_I: self.WHO_AM_I, Reg.CTRL_REG1: 0x07})
        self.world = world
        self.read_only = frozenset({Reg.WHO_AM_I, Reg.OUT_TEMP, Reg.STATUS_REG, *range(0x28, 0x2E)})

    def odr_hz(self) -> float | None:
        c1 = self.regs[Reg.CTRL_REG1]
        if not c1 & 0x08 or not c1 & 0x07:         # PD=0 power-down; no axis = sleep
            return None
        return float(_ODR_BY_CODE[c1 >> 6])

    def rad_s_per_lsb(self) -> float:
        return _MDPS_BY_CODE[(self.regs[Reg.CTRL_REG4] >> 4) & 0x3] * 1e-3 * DEG

    def produce(self, t_s: float) -> None:
        w = self.world.gyro_rad_s(t_s)
        s = self.rad_s_per_lsb()
        struct.pack_into("<3h", self.regs, Reg.OUT_X_L, *(clamp_int16(v / s) for v in w))
        self.regs[Reg.OUT_TEMP] = int(round(TEMP_REF_C - self.world.temperature_c)) & 0xFF

    def read_register(self, reg: int) -> int:
        if reg == Reg.STATUS_REG:
            return (STATUS_ZYXDA | 0x07 if self.ready else 0) | (STATUS_ZYXOR | 0x70 if self.overrun else 0)
        return self.regs[reg]

    def is_output(self, reg: int) -> bool:
        return 0x28 <= reg <= 0x2D
