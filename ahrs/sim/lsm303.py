"""Register-level LSM303DLM (reference/minimu9.md §2): accelerometer (left-justified 12-bit,
little-endian, MSB auto-increment) and magnetometer (big-endian X, Z, Y; increments without a
flag; -4096 on overflow; WHO_AM_I_M 0x3C; idle at reset)."""
from __future__ import annotations

import struct

from ..clock import Clock
from ..drivers.lsm303 import (ACCEL_FULL_SCALE, ACCEL_ODR, G_M_S2, MAG_GAIN, MAG_ODR, MAG_OVERFLOW,
                              WHO_AM_I_M_DLM, AccelReg, MagReg)
from .chip import SimChip
from .world import World

_ACCEL_ODR_BY_CODE = {code: hz for hz, code in ACCEL_ODR.items()}
_MG_PER_DIGIT_BY_CODE = {code: mg for code, mg in ACCEL_FULL_SCALE.values()}
_MAG_ODR_BY_CODE = {code: hz for hz, code in MAG_ODR.items()}
_MAG_GAIN_BY_CODE = {code: (xy, z) for code, xy, z in MAG_GAIN.values()}


class SimLsm303DlmAccel(SimChip):
    def __init__(self, clock: Clock, world: World):
        super().__init__(clock, {AccelReg.CTRL_REG1_A: 0x07})
        self.world = world
        self.read_only = frozenset({AccelReg.STATUS_REG_A, *range(0x28, 0x2E)})

    def odr_hz(self) -> float | None:
        c1 = self.regs[AccelReg.CTRL_REG1_A]
        pm = c1 >> 5
        if pm == 0 or not c1 & 0x07:
            return None
        if pm != 0b001:                                  # low-power modes: 0.5 .. 10 Hz
            return {2: 0.5, 3: 1.0, 4: 2.0, 5: 5.0, 6: 10.0}.get(pm, None)
        return float(_ACCEL_ODR_BY_CODE[(c1 >> 3) & 0x3])

    def produce(self, t_s: float) -> None:
        mg_per_digit = _MG_PER_DIGIT_BY_CODE.get((self.regs[AccelReg.CTRL_REG4_A] >> 4) & 0x3, 1.0)
        a = self.world.accel_m_s2(t_s)
        digits = [max(-2048, min(2047, int(round(v / G_M_S2 * 1000.0 / mg_per_digit)))) for v in a]
        struct.pack_into("<3h", self.regs, AccelReg.OUT_X_L_A, *(d * 16 for d in digits))  # left-justified

    def read_register(self, reg: int) -> int:
        if reg == AccelReg.STATUS_REG_A:
            return (0x0F if self.ready else 0) | (0xF0 if self.overrun else 0)
        return self.regs[reg]

    def is_output(self, reg: int) -> bool:
        return 0x28 <= reg <= 0x2D


class SimLsm303DlmMag(SimChip):
    ALWAYS_INCREMENT = True

    def __init__(self, clock: Clock, world: World):
        super().__init__(clock, {MagReg.CRA_REG_M: 0x10, MagReg.CRB_REG_M: 0x20, MagReg.MR_REG_M: 0x03,
                                 MagReg.IRA_REG_M: 0x48, 0x0B: 0x34, 0x0C: 0x33,
                                 MagReg.WHO_AM_I_M: WHO_AM_I_M_DLM})
        self.world = world
        self.read_only = frozenset({*range(0x03, 0x0D), MagReg.WHO_AM_I_M})

    def odr_hz(self) -> float | None:
        if self.regs[MagReg.MR_REG_M] & 0x03 != 0:       # single/idle/sleep: no continuous data
            return None
        return float(_MAG_ODR_BY_CODE[(self.regs[MagReg.CRA_REG_M] >> 2) & 0x7])

    def produce(self, t_s: float) -> None:
        xy, z = _MAG_GAIN_BY_CODE.get(self.regs[MagReg.CRB_REG_M] >> 5, (1100, 980))
        m = self.world.mag_gauss(t_s)
        counts = []
        for v, gain in ((m[0], xy), (m[2], z), (m[1], xy)):      # register order X, Z, Y
            c = int(round(v * gain))
            counts.append(c if -2048 <= c <= 2047 else MAG_OVERFLOW)
        struct.pack_into(">3h", self.regs, MagReg.OUT_X_H_M, *counts)

    def read_register(self, reg: int) -> int:
        if reg == MagReg.SR_REG_M:
            return 0x04 | (0x01 if self.ready else 0)           # REN | RDY
        return self.regs[reg]

    def is_output(self, reg: int) -> bool:
        return 0x03 <= reg <= 0x08
