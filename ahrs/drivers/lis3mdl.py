"""LIS3MDL magnetometer (MinIMU-9 v5 and v6, 0x1E on the board).

Facts: reference/minimu9.md §1.2 (WHO_AM_I 0x3D) and §4 (CTRL_REG1–5 use, 0x80|0x28 burst,
little-endian X, Y, Z, 6842/3421/2281/1711 LSB/gauss at ±4/8/12/16 G, Pololu's BDU in CTRL_REG5).
Field details not in the reference follow the LIS3MDL datasheet (DocID 024204), marked "datasheet".
A burst from OUT_X_L wraps from OUT_Z_H back to OUT_X_L, not on to TEMP_OUT (PX4 #12514), so the
read here is STATUS_REG + 6 data bytes: 7 bytes from 0xA7.

Rate: the nearest to SPEC §1's 220 Hz is FAST_ODR in ultra-high-performance mode, 155 Hz
(FAST_ODR rates by operating mode: LP 1000, MP 560, HP 300, UHP 155 Hz, datasheet).
"""
from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum

from ..bus import I2CBus
from ..clock import Clock
from .base import StatusXyzMag, check_choice


class Reg(IntEnum):
    WHO_AM_I = 0x0F
    CTRL_REG1 = 0x20
    CTRL_REG2 = 0x21
    CTRL_REG3 = 0x22
    CTRL_REG4 = 0x23
    CTRL_REG5 = 0x24
    STATUS_REG = 0x27
    OUT_X_L = 0x28
    TEMP_OUT_L = 0x2E
    TEMP_OUT_H = 0x2F
    INT_CFG = 0x30


WHO_AM_I = 0x3D                                   # §1.2
# Operating modes: OM (CTRL_REG1 6:5) and OMZ (CTRL_REG4 3:2) codes (datasheet).
MODE_CODE = {"low-power": 0b00, "medium": 0b01, "high": 0b10, "ultra-high": 0b11}
# Output data rate in Hz → (DO bits 4:2, FAST_ODR, operating mode or None = any) (datasheet).
ODR = {0.625: (0b000, False, None), 1.25: (0b001, False, None), 2.5: (0b010, False, None),
       5: (0b011, False, None), 10: (0b100, False, None), 20: (0b101, False, None),
       40: (0b110, False, None), 80: (0b111, False, None),
       155: (0b000, True, "ultra-high"), 300: (0b000, True, "high"), 560: (0b000, True, "medium"),
       1000: (0b000, True, "low-power")}
# CTRL_REG2 FS bits (6:5) and LSB/gauss (§4).
FULL_SCALE = {4: (0b00, 6842), 8: (0b01, 3421), 12: (0b10, 2281), 16: (0b11, 1711)}
CTRL1_FAST_ODR = 0x02
CTRL3_MD_CONTINUOUS = 0b00                        # reset 0b11 = power-down (datasheet)
CTRL5_BDU = 0x40
STATUS_ZYXDA, STATUS_ZYXOR = 0x08, 0x80
CLIP = (-32768, 32767)


@dataclass(frozen=True)
class Lis3mdlConfig:
    odr_hz: float = 155                 # nearest to SPEC §1's 220 Hz (UHP + FAST_ODR)
    range_gauss: int = 8                # nearest range holding SPEC §1's ±5.6 gauss
    mode: str = "ultra-high"            # X/Y and Z operating mode (lowest noise)
    bdu: bool = True                    # Pololu's default (§2.3 "Design note on BDU")

    def __post_init__(self):
        check_choice("LIS3MDL rate (Hz)", self.odr_hz, ODR)
        check_choice("LIS3MDL range (gauss)", self.range_gauss, FULL_SCALE)
        check_choice("LIS3MDL operating mode", self.mode, MODE_CODE)
        needed = ODR[self.odr_hz][2]
        if needed is not None and needed != self.mode:
            raise ValueError(f"LIS3MDL {self.odr_hz} Hz needs the {needed!r} operating mode, not {self.mode!r}")

    def registers(self) -> list[tuple[Reg, int]]:
        do, fast, _ = ODR[self.odr_hz]
        om = MODE_CODE[self.mode]
        return [(Reg.CTRL_REG1, om << 5 | do << 2 | (CTRL1_FAST_ODR if fast else 0)),   # TEMP_EN=0, ST=0
                (Reg.CTRL_REG2, FULL_SCALE[self.range_gauss][0] << 5),
                (Reg.CTRL_REG4, om << 2),                                   # OMZ, BLE=0
                (Reg.CTRL_REG5, CTRL5_BDU if self.bdu else 0x00),
                (Reg.CTRL_REG3, CTRL3_MD_CONTINUOUS)]                       # last: start converting

    @property
    def gauss_per_lsb(self) -> float:
        return 1.0 / FULL_SCALE[self.range_gauss][1]


class Lis3mdlMag(StatusXyzMag):
    STATUS_REG = Reg.STATUS_REG
    CLIP = CLIP

    def __init__(self, bus: I2CBus, addr: int, clock: Clock, config: Lis3mdlConfig = Lis3mdlConfig()):
        super().__init__(bus, addr, clock, config, config.gauss_per_lsb)

    def registers(self) -> list[tuple[int, int]]:
        return self.config.registers()               # last: CTRL_REG3 continuous (checked after a reset)
