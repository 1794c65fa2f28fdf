"""What the chips' digital filters do to a signal: bandwidth and delay per configuration (datasheets).

The simulator's register models quantise and clip but do not filter; the board replay
(board_replay.py) band-limits the truth with these figures; `tell_delay` gives a filter the gyro's
group delay (`gyro_delay_s`) so the estimate it reports is not late by it: the service does so
unless AHRS_QF_LEAD is 0, and a tlog records the delay (`tlog.Recorder`) so a replay of it
reproduces the unit's estimate.
"""
from __future__ import annotations

import math

# Gyro bandwidth (Hz) by (ODR, CTRL_REG1 BW code): L3G4200D datasheet Table 21; L3GD20 Table 21
# (95/190/380/760 Hz); L3GD20H Table 20 (100/200/400/800 Hz with LOW_ODR = 0).
_L3G_BW = {100: (12.5, 25, 25, 25), 200: (12.5, 25, 50, 70), 400: (20, 25, 50, 110), 800: (30, 35, 50, 110),
           95: (12.5, 25, 25, 25), 190: (12.5, 25, 50, 70), 380: (20, 25, 50, 100), 760: (30, 35, 50, 100)}
# Noise densities (datasheet "rate noise density" / "acceleration noise density"): dps/√Hz, g/√Hz.
_GYRO_DENSITY_DPS = {"L3G4200D": 0.03, "L3GD20": 0.03, "L3GD20H": 0.011, "LSM6DS33": 0.007, "LSM6DSO": 0.0038}
_ACCEL_DENSITY_G = {"LSM303DLH": 220e-6, "LSM303DLM": 220e-6, "LSM303DLHC": 220e-6, "LSM303D": 150e-6,
                    "LSM6DS33": 90e-6, "LSM6DSO": 70e-6}
# Magnetometer RMS noise (gauss): LIS3MDL datasheet Table 2 (UHP, ±4..±16 G ≈ 3–4 mG); the
# LSM303 family ≈ 5 mG at its low ranges (datasheets give resolution only; measured boards agree).
_MAG_NOISE_GAUSS = {"LIS3MDL": 0.004, "LSM303D": 0.005, "LSM303DLH": 0.005, "LSM303DLM": 0.005,
                    "LSM303DLHC": 0.005}


def _odr(cfg, role: str) -> float:
    if role == "accel":
        return float(getattr(cfg, "odr_hz", None) or cfg.accel_odr_hz)
    if role == "mag":
        return float(getattr(cfg, "odr_hz", None) or cfg.mag_odr_hz)
    return float(cfg.odr_hz)


def bandwidth_hz(chip: str, role: str, cfg) -> float:
    """The -3 dB bandwidth of the chip's output for configuration `cfg` (datasheet)."""
    odr = _odr(cfg, role)
    if role == "gyro" and chip.startswith("L3G"):
        return float(_L3G_BW[int(odr)][cfg.bandwidth_code])
    if role == "gyro":                                   # LSM6 gyro LPF1 default: about ODR/3
        return odr / 3.0
    if chip == "LSM303D" and role == "accel":            # ODR/2 digital filter behind the 773 Hz AA
        return odr / 2.0
    return odr / 2.0                                     # accel digital LPF and mag averaging: ODR/2


def gyro_delay_s(chip: str, cfg) -> float:
    """Group delay at low frequency of the gyro's output: a 2nd-order Butterworth at its bandwidth,
    √2/(2π·f_c) (18 ms at the paper's 12.5 Hz, 4.5 ms at 50 Hz)."""
    return math.sqrt(2.0) / (2.0 * math.pi * bandwidth_hz(chip, "gyro", cfg))


def board_gyro_delay_s(board) -> float:
    """The gyro delay of an opened board (0 when it does not say which chip and configuration)."""
    info, config = getattr(board, "info", None), getattr(board, "config", None)
    if info is None or config is None:
        return 0.0
    return gyro_delay_s(info.gyro[0], config.gyro)


def tell_delay(filt, delay_s: float) -> None:
    """Give `filt` a gyro delay to make up when it takes one (`set_delay`, optional; 0 = none)."""
    set_delay = getattr(filt, "set_delay", None)
    if set_delay is not None:
        set_delay(delay_s)
