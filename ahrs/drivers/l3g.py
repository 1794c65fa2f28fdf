"""L3G-family gyroscopes: L3G4200D (MinIMU-9 v0/v1), L3GD20 (v2), L3GD20H (v3).

Facts: reference/minimu9.md §3 (L3G4200D in full) and §4 (the others). The three chips share
the register map used here. Output words are little-endian int16 X, Y, Z from OUT_X_L;
multi-byte reads need the sub-address MSB (0x80) (§3.3). OUT_TEMP is about -1 LSB/°C with an
uncalibrated offset (§3.3).

FIFO (§3.4): with `fifo=True` (the default) the chip runs in stream mode (FM=010, FIFO_EN in
CTRL_REG5) and `read()` takes every stored sample: FIFO_SRC_REG first, then one 6·N-byte burst
from 0xA8 (the pointer rolls over 0x2D→0x28 while the FIFO is enabled; the bus does I2C_RDWR,
so there is no 32-byte limit, §5.3). Samples are stamped at the nominal interval back from the
read time (§7: the chips give no per-sample time) on the chip's measured rate (timing.py: the
L3GD20H's "100 Hz" is 94.7 Hz, every oscillator is off by a few percent). FIFO_SRC's FSS field has 5 bits for a 32-deep
FIFO; OVRN set means "completely filled", so a full FIFO is read as 32 samples and the oldest
is flagged `overrun` (stream mode may have overwritten older ones).
"""
from __future__ import annotations

import struct
from dataclasses import dataclass
from enum import IntEnum

from ..bus import I2CBus
from ..clock import Clock
from ..types import GyroSample
from .base import AUTO_INCREMENT, DPS_TO_RAD_S, SensorHealth, Settle, check_choice, write_registers
from .timing import SampleClock


class Reg(IntEnum):
    WHO_AM_I = 0x0F
    CTRL_REG1 = 0x20
    CTRL_REG2 = 0x21
    CTRL_REG3 = 0x22
    CTRL_REG4 = 0x23
    CTRL_REG5 = 0x24
    REFERENCE = 0x25
    OUT_TEMP = 0x26
    STATUS_REG = 0x27
    OUT_X_L = 0x28
    OUT_X_H = 0x29
    OUT_Y_L = 0x2A
    OUT_Y_H = 0x2B
    OUT_Z_L = 0x2C
    OUT_Z_H = 0x2D
    FIFO_CTRL_REG = 0x2E
    FIFO_SRC_REG = 0x2F
    INT1_CFG = 0x30
    LOW_ODR = 0x39                 # L3GD20H only (§4: Pololu writes 0)


WHO_AM_I = {0xD3: "L3G4200D", 0xD4: "L3GD20", 0xD7: "L3GD20H"}   # §1.2
CHIPS = tuple(WHO_AM_I.values())

# Full scale: CTRL_REG4 FS bits (5:4) and sensitivity in mdps/digit (§3.1, §3.3; §4 for the
# L3GD20/L3GD20H, whose lowest range is ±250/±245 dps at the same 8.75 mdps).
FULL_SCALE = {250: (0b00, 8.75), 500: (0b01, 17.5), 2000: (0b10, 70.0)}
FULL_SCALE_BY_CHIP = {
    "L3G4200D": FULL_SCALE,
    "L3GD20": FULL_SCALE,
    "L3GD20H": {245: (0b00, 8.75), 500: (0b01, 17.5), 2000: (0b10, 70.0)},
}
# Output data rate: CTRL_REG1 DR bits (7:6) (§3.1; L3GD20 95/190/380/760 Hz and L3GD20H with
# LOW_ODR=0 100/200/400/800 Hz, §4).
ODR = {100: 0b00, 200: 0b01, 400: 0b10, 800: 0b11}
ODR_BY_CHIP = {
    "L3G4200D": ODR,
    "L3GD20": {95: 0b00, 190: 0b01, 380: 0b10, 760: 0b11},
    "L3GD20H": ODR,
}

STATUS_ZYXDA = 0x08   # new X, Y and Z data (§3.3)
STATUS_ZYXOR = 0x80   # new data overwrote unread data
TEMP_REF_C = 25.0     # OUT_TEMP ≈ 25 - raw °C (ST support, §3.3); relative only

CTRL1_PD = 0x08                  # CTRL_REG1 bit 3: 1 = normal mode (§3.1)
CTRL1_XYZ = 0x07                 # Z, Y, X enable
CTRL4_BDU = 0x80                 # CTRL_REG4 bit 7
CTRL5_FIFO_EN = 0x40             # CTRL_REG5 bit 6 (§3.4)
FIFO_MODE_BYPASS = 0b000         # FIFO_CTRL_REG FM bits 7:5 (§3.4)
FIFO_MODE_STREAM = 0b010
FIFO_SRC_WTM, FIFO_SRC_OVRN, FIFO_SRC_EMPTY, FIFO_SRC_FSS = 0x80, 0x40, 0x20, 0x1F
FIFO_DEPTH = 32                  # samples (§3.4)
TEMP_PERIOD_S = 1.0              # OUT_TEMP is read at most this often in FIFO mode


@dataclass(frozen=True)
class L3gConfig:
    """Gyro settings in physical units; the register bytes come from the tables above."""
    odr_hz: int = 100           # SPEC §1: 100 Hz
    range_dps: int = 2000       # SPEC §1: 2000 dps
    bandwidth_code: int = 0b00  # CTRL_REG1 BW: 12.5 Hz cut-off at 100 Hz ODR (§3.1)
    bdu: bool = False           # SPEC §1 "continuous update" (BDU=0); FIFO reads are whole samples
    fifo: bool = True           # stream mode: no sample lost when the reader is late (§3.4)
    fifo_watermark: int = 16    # FIFO_CTRL_REG WTM (samples): FIFO_SRC WTM flag threshold
    chip: str = "L3G4200D"

    def __post_init__(self):
        check_choice("L3G chip", self.chip, FULL_SCALE_BY_CHIP)
        check_choice(f"{self.chip} output data rate (Hz)", self.odr_hz, ODR_BY_CHIP[self.chip])
        check_choice(f"{self.chip} full scale (dps)", self.range_dps, FULL_SCALE_BY_CHIP[self.chip])
        if not 0 <= self.bandwidth_code <= 3 or not 0 <= self.fifo_watermark <= 31:
            raise ValueError(f"bandwidth_code must be 0..3 and fifo_watermark 0..31 ({self})")

    def registers(self) -> list[tuple[Reg, int]]:
        """(register, value) in write order: CTRL_REG4 before CTRL_REG1 (Pololu AHRS, §3.2)."""
        fs_code, _ = FULL_SCALE_BY_CHIP[self.chip][self.range_dps]
        ctrl1 = ODR_BY_CHIP[self.chip][self.odr_hz] << 6 | self.bandwidth_code << 4 | CTRL1_PD | CTRL1_XYZ
        regs: list[tuple[Reg, int]] = []
        if self.chip == "L3GD20H":
            regs.append((Reg.LOW_ODR, 0x00))                     # LOW_ODR=0: the DR table above (§4)
        regs += [(Reg.CTRL_REG2, 0x00),                          # HPF normal mode, unused (§3.2)
                 (Reg.CTRL_REG3, 0x00),                          # no interrupts
                 (Reg.CTRL_REG4, (CTRL4_BDU if self.bdu else 0) | fs_code << 4),   # BLE=0
                 (Reg.CTRL_REG5, CTRL5_FIFO_EN if self.fifo else 0x00),
                 # FM=010 stream (overwrite oldest) with WTM = watermark, or FM=000 bypass (§3.4).
                 (Reg.FIFO_CTRL_REG, ((FIFO_MODE_STREAM << 5) | self.fifo_watermark) if self.fifo
                  else FIFO_MODE_BYPASS << 5),
                 (Reg.CTRL_REG1, ctrl1)]
        return regs

    @property
    def rad_s_per_lsb(self) -> float:
        return FULL_SCALE_BY_CHIP[self.chip][self.range_dps][1] * 1e-3 * DPS_TO_RAD_S


class L3gGyro:
    """One L3G gyro on `bus` at `addr`; `read()` returns the new samples since the last call."""

    def __init__(self, bus: I2CBus, addr: int, clock: Clock, config: L3gConfig = L3gConfig()):
        self.bus, self.addr, self.clock, self.config = bus, addr, clock, config
        self._scale = config.rad_s_per_lsb
        self.timing = SampleClock(config.odr_hz)
        self._temp_c: float | None = None
        self._temp_t_s = -float("inf")
        self._settle = Settle()
        self.health = SensorHealth()

    def configure(self) -> None:
        write_registers(self.bus, self.addr, self.config.registers())
        self._settle.arm()
        self.timing.restart()
        self._temp_t_s = -float("inf")

    def is_configured(self) -> bool:
        """True if CTRL_REG1 still holds what `configure()` wrote (False after a chip reset)."""
        return self.bus.read(self.addr, Reg.CTRL_REG1, 1)[0] == self.config.registers()[-1][1]

    def read(self) -> list[GyroSample]:
        return self._read_fifo() if self.config.fifo else self._read_single()

    def _sample(self, t_s: float, raw: tuple[int, int, int], temp_c: float | None, overrun: bool) -> GyroSample:
        s = self._scale
        self.health.observe(raw, (-32768, 32767))
        return GyroSample(t_s, (raw[0] * s, raw[1] * s, raw[2] * s), raw, temp_c, overrun)

    def _read_single(self) -> list[GyroSample]:
        # One burst: OUT_TEMP, STATUS_REG, then X, Y, Z (§5.2 "status folded into the transaction").
        data = self.bus.read(self.addr, Reg.OUT_TEMP | AUTO_INCREMENT, 8)
        status = data[1]
        if not status & STATUS_ZYXDA:
            self.timing.empty(self.clock.now_s())
            return []
        if self._settle.drop():
            return []
        raw = struct.unpack_from("<3h", data, 2)
        temp_c = TEMP_REF_C - struct.unpack_from("b", data, 0)[0]
        t_s, made = self.timing.ready(self.clock.now_s())
        return [self._sample(t_s, raw, temp_c, bool(status & STATUS_ZYXOR) or made > 1)]

    def _read_fifo(self) -> list[GyroSample]:
        src = self.bus.read(self.addr, Reg.FIFO_SRC_REG, 1)[0]
        full = bool(src & FIFO_SRC_OVRN)
        n = FIFO_DEPTH if full else src & FIFO_SRC_FSS
        if n == 0:
            self.timing.empty(self.clock.now_s())
            return []
        data = self.bus.read(self.addr, Reg.OUT_X_L | AUTO_INCREMENT, 6 * n)
        now = self.clock.now_s()
        if now - self._temp_t_s >= TEMP_PERIOD_S:
            self._temp_c = TEMP_REF_C - struct.unpack("b", self.bus.read(self.addr, Reg.OUT_TEMP, 1))[0]
            self._temp_t_s = now
        if full:
            self.timing.overrun()           # older samples may be overwritten: count them no more
        stamps = self.timing.counted(now, n)
        out = []
        for i in range(n):
            if self._settle.drop():
                continue
            raw = struct.unpack_from("<3h", data, 6 * i)
            out.append(self._sample(stamps[i], raw, self._temp_c, full and i == 0))
        return out
