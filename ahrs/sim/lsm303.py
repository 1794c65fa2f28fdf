"""Register-level LSM303DLH, LSM303DLM and LSM303DLHC (reference/minimu9.md §2, §4).

Accelerometer: CTRL_REG1_A = 0x07 at reset (power-down, §2.1); DLH/DLM PM/DR fields, DLHC 4-bit
ODR field; 12-bit value left-justified in little-endian words (DLHC: 10 bits unless HR=1, 8 bits
with LPen, §4); sub-address MSB auto-increment; 0x0F answers 0x32 (DLH/DLM) / 0x33 (DLHC) as Linux
expects (§1.2). Magnetometer: big-endian, X, Z, Y (DLM, DLHC) or X, Y, Z (DLH); increments without
a flag; -4096 on an axis out of range; WHO_AM_I_M 0x3C (DLM, DLHC; the DLH has none and reads 0);
IRA..IRC "H43"; idle at reset (MR_REG_M = 0x03, §2.2).
"""
from __future__ import annotations

import struct

from ..clock import Clock
from ..drivers.lsm303 import (ACCEL_FULL_SCALE, ACCEL_ODR, DLH_MAG_GAIN, DLHC_ACCEL_FULL_SCALE, DLHC_ACCEL_ODR,
                              G_M_S2, MAG_GAIN, MAG_ODR, MAG_ORDER_XZY, MAG_OVERFLOW, WHO_AM_I_M_DLM,
                              AccelReg, MagReg)
from .chip import SimChip, SimStream
from .world import World

_LOW_POWER_HZ = {2: 0.5, 3: 1.0, 4: 2.0, 5: 5.0, 6: 10.0}              # DLH/DLM PM codes (§2.1)


class SimLsm303Accel(SimChip):
    CHIP = "LSM303DLM"

    def __init__(self, clock: Clock, world: World, seed: int = 0):
        who = 0x33 if self.CHIP == "LSM303DLHC" else 0x32
        super().__init__(clock, {AccelReg.CTRL_REG1_A: 0x07, AccelReg.WHO_AM_I_A: who}, seed)
        self.world = world
        self.read_only = frozenset({AccelReg.WHO_AM_I_A, AccelReg.STATUS_REG_A, *range(0x28, 0x2E)})
        self.accel = SimStream("accel", AccelReg.OUT_X_L_A, self.odr_hz, self._sample,
                               lambda c: struct.pack("<3h", *c), lambda: 0x7FF0)
        self.streams = [self.accel]

    def odr_hz(self) -> float | None:
        c1 = self.regs[AccelReg.CTRL_REG1_A]
        if not c1 & 0x07:
            return None
        if self.CHIP == "LSM303DLHC":
            code = c1 >> 4
            if code == 0:
                return None
            if code == 0b1000:
                return 1620.0 if c1 & 0x08 else None
            if code == 0b1001:
                return 5376.0 if c1 & 0x08 else 1344.0
            hz = {v: k for k, v in DLHC_ACCEL_ODR.items()}.get(code)
            return None if hz is None else float(hz)
        pm = c1 >> 5
        if pm == 0:
            return None
        if pm != 0b001:                                  # low-power modes: 0.5 .. 10 Hz
            return _LOW_POWER_HZ.get(pm)
        return float({v: k for k, v in ACCEL_ODR.items()}[(c1 >> 3) & 0x3])

    def _digits(self) -> tuple[float, int]:
        """(mg per 12-bit digit, left shift of the value in the word)."""
        c4 = self.regs[AccelReg.CTRL_REG4_A]
        fs = (c4 >> 4) & 0x3
        if self.CHIP == "LSM303DLHC":
            mg = {code: m for code, m in DLHC_ACCEL_FULL_SCALE.values()}[fs]
            if c4 & 0x08:
                return mg, 4                              # HR: 12 bits
            return (mg * 4, 6) if not self.regs[AccelReg.CTRL_REG1_A] & 0x08 else (mg * 16, 8)
        return {code: m for code, m in ACCEL_FULL_SCALE.values()}.get(fs, 1.0), 4

    def _sample(self, t_s: float):
        mg, shift = self._digits()
        bits = 16 - shift
        lo, hi = -(1 << (bits - 1)), (1 << (bits - 1)) - 1
        a = self.world.accel_m_s2(t_s)
        digits = [max(lo, min(hi, int(round(v / G_M_S2 * 1000.0 / mg)))) for v in a]
        return tuple(d << shift for d in digits)      # left-justified (§2.1)

    def status(self, reg: int) -> int | None:
        if reg == AccelReg.STATUS_REG_A:
            s = self.accel
            return (0x0F if s.ready else 0) | (0xF0 if s.overrun else 0)
        return None


class SimLsm303Mag(SimChip):
    CHIP = "LSM303DLM"
    ALWAYS_INCREMENT = True

    def __init__(self, clock: Clock, world: World, seed: int = 0):
        reset = {MagReg.CRA_REG_M: 0x10, MagReg.CRB_REG_M: 0x20, MagReg.MR_REG_M: 0x03,
                 MagReg.IRA_REG_M: 0x48, MagReg.IRB_REG_M: 0x34, MagReg.IRC_REG_M: 0x33}
        if self.CHIP != "LSM303DLH":
            reset[MagReg.WHO_AM_I_M] = WHO_AM_I_M_DLM
        super().__init__(clock, reset, seed)
        self.world = world
        self.read_only = frozenset({*range(0x03, 0x0D), MagReg.WHO_AM_I_M})
        self._xzy = MAG_ORDER_XZY[self.CHIP]
        self._gains = DLH_MAG_GAIN if self.CHIP == "LSM303DLH" else MAG_GAIN
        self.mag = SimStream("mag", MagReg.OUT_X_H_M, self.odr_hz, self._sample, self._pack, lambda: MAG_OVERFLOW)
        self.streams = [self.mag]

    def odr_hz(self) -> float | None:
        if self.regs[MagReg.MR_REG_M] & 0x03 != 0:       # single/idle/sleep: no continuous data
            return None
        code = (self.regs[MagReg.CRA_REG_M] >> 2) & 0x7
        if code == 0b111 and self.CHIP == "LSM303DLH":
            return None                                   # "not used" on the DLH (§2.2)
        return float({v: k for k, v in MAG_ODR.items()}[code])

    def _sample(self, t_s: float):
        _, xy, z = {g[0]: g for g in self._gains.values()}.get(self.regs[MagReg.CRB_REG_M] >> 5, (0, 1100, 980))
        m = self.world.mag_gauss(t_s)
        out = []
        for v, gain in ((m[0], xy), (m[1], xy), (m[2], z)):
            c = int(round(v * gain))
            out.append(c if -2048 <= c <= 2047 else MAG_OVERFLOW)
        return tuple(out)

    def _pack(self, c) -> bytes:
        x, y, z = c
        return struct.pack(">3h", x, z, y) if self._xzy else struct.pack(">3h", x, y, z)

    def status(self, reg: int) -> int | None:
        if reg == MagReg.SR_REG_M:
            return 0x04 | (0x01 if self.mag.ready else 0)           # REN | RDY
        return None


class SimLsm303DlhAccel(SimLsm303Accel):
    CHIP = "LSM303DLH"


class SimLsm303DlmAccel(SimLsm303Accel):
    CHIP = "LSM303DLM"


class SimLsm303DlhcAccel(SimLsm303Accel):
    CHIP = "LSM303DLHC"


class SimLsm303DlhMag(SimLsm303Mag):
    CHIP = "LSM303DLH"


class SimLsm303DlmMag(SimLsm303Mag):
    CHIP = "LSM303DLM"


class SimLsm303DlhcMag(SimLsm303Mag):
    CHIP = "LSM303DLHC"
