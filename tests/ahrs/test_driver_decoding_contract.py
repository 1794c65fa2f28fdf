"""The drivers' decoding and configuration bytes, chip by chip (issue 14 part 4: each test kills
mutants of ahrs/drivers/{lsm6,lis3mdl,l3g,lsm303,lsm303d}.py that no other test noticed).

The expected bytes are written out here from the register layouts in reference/minimu9.md and the
datasheets it cites (section given per table), never taken from the drivers' own tables; samples
come from the real drivers reading the register-level simulator (ahrs/sim) on a FakeClock.
"""
from __future__ import annotations

import math
import struct

import pytest

from ahrs.clock import FakeClock
from ahrs.drivers import l3g, lis3mdl, lsm303, lsm303d, lsm6
from ahrs.drivers.minimu9 import open_board
from ahrs.sim.board import SimBoard
from ahrs.sim.errors import ErrorModel, GyroErrors
from ahrs.sim.motion import Still

G = 9.80665
DEG = math.pi / 180.0


def sim(version, t0=10.0, errors=None, **kw):
    clock = FakeClock(t0)
    return clock, SimBoard(clock, Still(), errors, version=version, **kw)


# ================================ configuration: choices and their messages ================================
@pytest.mark.parametrize("make, what", [
    (lambda: lsm6.Lsm6GyroConfig(chip="LSM6DS3"), "unsupported LSM6 chip 'LSM6DS3'; the chip offers LSM6DS33, LSM6DSO"),
    (lambda: lsm6.Lsm6AccelConfig(chip="LSM6DS3"), "unsupported LSM6 chip 'LSM6DS3'"),
    (lambda: lsm6.Lsm6GyroConfig(odr_hz=100), "unsupported LSM6DS33 gyro rate (Hz) 100; the chip offers 12.5, 26,"),
    (lambda: lsm6.Lsm6GyroConfig(range_dps=250), "unsupported LSM6DS33 gyro range (dps) 250; the chip offers 245,"),
    (lambda: lsm6.Lsm6GyroConfig(range_dps=245, chip="LSM6DSO"), "unsupported LSM6DSO gyro range (dps) 245"),
    (lambda: lsm6.Lsm6AccelConfig(odr_hz=417), "unsupported LSM6DS33 accelerometer rate (Hz) 417"),
    (lambda: lsm6.Lsm6AccelConfig(odr_hz=416, chip="LSM6DSO"), "unsupported LSM6DSO accelerometer rate (Hz) 416"),
    (lambda: lsm6.Lsm6AccelConfig(range_g=6), "unsupported LSM6DS33 accelerometer range (g) 6; the chip offers 2, 4,"),
    (lambda: lis3mdl.Lis3mdlConfig(odr_hz=220), "unsupported LIS3MDL rate (Hz) 220; the chip offers 0.625,"),
    (lambda: lis3mdl.Lis3mdlConfig(range_gauss=5.6), "unsupported LIS3MDL range (gauss) 5.6; the chip offers 4, 8,"),
    (lambda: lis3mdl.Lis3mdlConfig(mode="turbo"), "unsupported LIS3MDL operating mode 'turbo'; the chip offers"),
    (lambda: lis3mdl.Lis3mdlConfig(odr_hz=155, mode="high"),
     "LIS3MDL 155 Hz needs the 'ultra-high' operating mode, not 'high'"),
    (lambda: lis3mdl.Lis3mdlConfig(odr_hz=1000, mode="ultra-high"),
     "LIS3MDL 1000 Hz needs the 'low-power' operating mode, not 'ultra-high'"),
    (lambda: l3g.L3gConfig(chip="L3G4300D"), "unsupported L3G chip 'L3G4300D'; the chip offers L3G4200D, L3GD20,"),
    (lambda: l3g.L3gConfig(odr_hz=95), "unsupported L3G4200D output data rate (Hz) 95; the chip offers 100, 200,"),
    (lambda: l3g.L3gConfig(range_dps=245), "unsupported L3G4200D full scale (dps) 245; the chip offers 250, 500,"),
    (lambda: l3g.L3gConfig(range_dps=250, chip="L3GD20H"), "unsupported L3GD20H full scale (dps) 250"),
    (lambda: lsm303.AccelConfig(chip="LSM303D"), "unsupported LSM303 accelerometer 'LSM303D'; the chip offers"),
    (lambda: lsm303.AccelConfig(odr_hz=200), "unsupported LSM303DLM accelerometer rate (Hz) 200; the chip offers 50,"),
    (lambda: lsm303.AccelConfig(range_g=16), "unsupported LSM303DLM accelerometer range (g) 16; the chip offers 2,"),
    (lambda: lsm303.MagConfig(chip="LIS3MDL"), "unsupported LSM303 magnetometer 'LIS3MDL'; the chip offers"),
    (lambda: lsm303.MagConfig(odr_hz=220, chip="LSM303DLH"), "unsupported LSM303DLH magnetometer rate (Hz) 220"),
    (lambda: lsm303.MagConfig(range_gauss=4.5), "unsupported LSM303DLM magnetometer range (gauss) 4.5"),
    (lambda: lsm303d.Lsm303dConfig(accel_odr_hz=500), "unsupported LSM303D accelerometer rate (Hz) 500"),
    (lambda: lsm303d.Lsm303dConfig(accel_range_g=3), "unsupported LSM303D accelerometer range (g) 3"),
    (lambda: lsm303d.Lsm303dConfig(mag_odr_hz=200), "unsupported LSM303D magnetometer rate (Hz) 200"),
    (lambda: lsm303d.Lsm303dConfig(mag_range_gauss=16), "unsupported LSM303D magnetometer range (gauss) 16"),
    (lambda: lsm303d.Lsm303dConfig(mag_odr_hz=100, accel_odr_hz=50),
     "LSM303D: a 100 Hz magnetometer needs an accelerometer rate above 50 Hz"),
])
def test_a_setting_the_chip_cannot_do_is_refused_naming_it(make, what):
    with pytest.raises(ValueError) as err:
        make()
    assert str(err.value).startswith(what)


def test_the_dlhc_accelerometer_rate_table_is_its_own():
    """DLHC CTRL_REG1_A ODR (§4: 1/10/25/50/100/200/400/1344 Hz) is not the DLM's (50/100/400/1000)."""
    assert lsm303.AccelConfig(odr_hz=25, chip="LSM303DLHC").odr_hz == 25
    with pytest.raises(ValueError, match="LSM303DLHC accelerometer rate"):
        lsm303.AccelConfig(odr_hz=1000, chip="LSM303DLHC")
    with pytest.raises(ValueError, match="LSM303DLHC accelerometer range"):
        lsm303.AccelConfig(range_g=6, chip="LSM303DLHC")
    assert lsm303.AccelConfig(range_g=16, chip="LSM303DLHC").m_s2_per_lsb == pytest.approx(12.0 / 16 * 1e-3 * G)
    assert lsm303.MagConfig(odr_hz=220, chip="LSM303DLHC").odr_hz == 220


@pytest.mark.parametrize("bw, wm, ok", [(0, 0, True), (3, 31, True), (4, 16, False), (-1, 16, False),
                                        (0, 32, False), (2, -1, False)])
def test_l3g_bandwidth_code_and_watermark_ranges(bw, wm, ok):
    """CTRL_REG1 BW is 2 bits (§3.1), FIFO_CTRL_REG WTM 5 bits (§3.4): 0..3 and 0..31, both ends in."""
    if ok:
        c = l3g.L3gConfig(bandwidth_code=bw, fifo_watermark=wm)
        assert (c.bandwidth_code, c.fifo_watermark) == (bw, wm)
    else:
        with pytest.raises(ValueError, match=r"^bandwidth_code must be 0\.\.3 and fifo_watermark 0\.\.31 \("):
            l3g.L3gConfig(bandwidth_code=bw, fifo_watermark=wm)


def test_lis3mdl_slow_rates_take_any_operating_mode():
    for mode in ("low-power", "medium", "high", "ultra-high"):
        assert lis3mdl.Lis3mdlConfig(odr_hz=10, mode=mode).mode == mode
    assert lis3mdl.Lis3mdlConfig(odr_hz=300, mode="high").odr_hz == 300


# ================================ configuration bytes, by hand from the datasheets ================================
# LIS3MDL (DocID 024204 §7): CTRL_REG1 = TEMP_EN | OM1:0 (6:5) | DO2:0 (4:2) | FAST_ODR (1) | ST;
# CTRL_REG2 FS1:0 (6:5); CTRL_REG3 MD1:0 (1:0, 00 continuous); CTRL_REG4 OMZ (3:2), BLE (1); CTRL_REG5 BDU (6).
@pytest.mark.parametrize("cfg, ctrl1, ctrl2, ctrl4, ctrl5", [
    (dict(odr_hz=80, mode="low-power", range_gauss=4, bdu=False), 0x1C, 0x00, 0x00, 0x00),
    (dict(odr_hz=10, mode="high", range_gauss=12, bdu=True), 0x50, 0x40, 0x08, 0x40),
    (dict(odr_hz=0.625, mode="medium", range_gauss=16, bdu=False), 0x20, 0x60, 0x04, 0x00),
    (dict(odr_hz=1000, mode="low-power", range_gauss=8, bdu=True), 0x02, 0x20, 0x00, 0x40),
    (dict(odr_hz=155, mode="ultra-high", range_gauss=8, bdu=True), 0x62, 0x20, 0x0C, 0x40),
])
def test_lis3mdl_registers(cfg, ctrl1, ctrl2, ctrl4, ctrl5):
    assert lis3mdl.Lis3mdlConfig(**cfg).registers() == [(0x20, ctrl1), (0x21, ctrl2), (0x23, ctrl4), (0x24, ctrl5),
                                                        (0x22, 0x00)]


# LSM6DS33 (DocID 027925 §9) / LSM6DSO (DS12140 §9): CTRL1_XL = ODR_XL (7:4) | FS_XL (3:2: 00 ±2 g, 01 ±16 g,
# 10 ±4 g, 11 ±8 g); CTRL2_G = ODR_G (7:4) | FS_G (3:2: 00 245/250, 01 500, 10 1000, 11 2000 dps);
# CTRL3_C BDU (6), IF_INC (2); FIFO: DS33 FIFO_CTRL3 (0x08) DEC_FIFO_GYRO (5:3), FIFO_CTRL5 (0x0A)
# ODR_FIFO (6:3) | FIFO_MODE (2:0, 110 continuous); DSO FIFO_CTRL3 (0x09) BDR_GY (7:4), FIFO_CTRL4 (0x0A) FIFO_MODE.
@pytest.mark.parametrize("cfg, regs", [
    (dict(odr_hz=104, range_dps=2000, fifo=False, bdu=False), [(0x12, 0x04), (0x16, 0x00), (0x0A, 0x00), (0x11, 0x4C)]),
    (dict(odr_hz=208, range_dps=245, fifo=True, bdu=True),
     [(0x12, 0x44), (0x16, 0x00), (0x0A, 0x00), (0x08, 0x08), (0x0A, 0x2E), (0x11, 0x50)]),
    (dict(odr_hz=1660, range_dps=1000, fifo=True, bdu=False, chip="LSM6DS33"),
     [(0x12, 0x04), (0x16, 0x00), (0x0A, 0x00), (0x08, 0x08), (0x0A, 0x46), (0x11, 0x88)]),
    (dict(odr_hz=52, range_dps=500, fifo=True, bdu=True, chip="LSM6DSO"),
     [(0x12, 0x44), (0x16, 0x00), (0x0A, 0x00), (0x09, 0x30), (0x0A, 0x06), (0x11, 0x34)]),
    (dict(odr_hz=1667, range_dps=250, fifo=False, bdu=True, chip="LSM6DSO"),
     [(0x12, 0x44), (0x16, 0x00), (0x0A, 0x00), (0x11, 0x80)]),
])
def test_lsm6_gyro_registers(cfg, regs):
    assert lsm6.Lsm6GyroConfig(**cfg).registers() == regs


@pytest.mark.parametrize("range_g, fs_bits, mg", [(2, 0b00, 0.061), (16, 0b01, 0.488), (4, 0b10, 0.122),
                                                  (8, 0b11, 0.244)])
@pytest.mark.parametrize("bdu", [False, True])
def test_lsm6_accel_registers_and_sensitivity(range_g, fs_bits, mg, bdu):
    c = lsm6.Lsm6AccelConfig(odr_hz=26, range_g=range_g, bdu=bdu)
    assert c.registers() == [(0x12, (0x40 if bdu else 0x00) | 0x04), (0x10, 0x20 | fs_bits << 2)]
    assert c.m_s2_per_lsb == pytest.approx(mg * 1e-3 * G)


# L3G4200D / L3GD20 / L3GD20H (§3.1–3.4, §4): CTRL_REG1 = DR (7:6) | BW (5:4) | PD (3) | Zen Yen Xen;
# CTRL_REG4 = BDU (7) | BLE (6) | FS (5:4: 00 250/245, 01 500, 10 2000); CTRL_REG5 FIFO_EN (6);
# FIFO_CTRL_REG = FM (7:5: 000 bypass, 010 stream) | WTM (4:0); L3GD20H LOW_ODR (0x39) first.
@pytest.mark.parametrize("cfg, regs", [
    (dict(chip="L3GD20H", odr_hz=200, range_dps=500, bandwidth_code=2, bdu=True, fifo=True, fifo_watermark=10),
     [(0x39, 0x00), (0x21, 0x00), (0x22, 0x00), (0x23, 0x90), (0x24, 0x40), (0x2E, 0x4A), (0x20, 0x6F)]),
    (dict(chip="L3G4200D", odr_hz=800, range_dps=250, bandwidth_code=3, bdu=False, fifo=False),
     [(0x21, 0x00), (0x22, 0x00), (0x23, 0x00), (0x24, 0x00), (0x2E, 0x00), (0x20, 0xFF)]),
    (dict(chip="L3GD20", odr_hz=95, range_dps=2000, bandwidth_code=0, bdu=False, fifo=True, fifo_watermark=31),
     [(0x21, 0x00), (0x22, 0x00), (0x23, 0x20), (0x24, 0x40), (0x2E, 0x5F), (0x20, 0x0F)]),
    (dict(chip="L3GD20H", odr_hz=100, range_dps=245, bandwidth_code=1, bdu=False, fifo=False),
     [(0x39, 0x00), (0x21, 0x00), (0x22, 0x00), (0x23, 0x00), (0x24, 0x00), (0x2E, 0x00), (0x20, 0x1F)]),
])
def test_l3g_registers(cfg, regs):
    assert l3g.L3gConfig(**cfg).registers() == regs


# LSM303D (DocID 023312 §8): CTRL1 = AODR (7:4) | BDU (3) | AZEN AYEN AXEN; CTRL2 = ABW (7:6) | AFS (5:3);
# CTRL5 = TEMP_EN | M_RES (6:5) | M_ODR (4:2); CTRL6 MFS (6:5); CTRL7 MD (1:0, 00 continuous).
@pytest.mark.parametrize("cfg, accel, mag", [
    (dict(accel_odr_hz=100, accel_range_g=16, accel_bandwidth_code=3, mag_odr_hz=25, mag_range_gauss=2, bdu=False),
     [(0x1F, 0x00), (0x21, 0xE0), (0x22, 0x00), (0x23, 0x00), (0x20, 0x67)],
     [(0x24, 0x6C), (0x25, 0x00), (0x26, 0x00)]),
    (dict(accel_odr_hz=1600, accel_range_g=6, accel_bandwidth_code=1, mag_odr_hz=100, mag_range_gauss=12, bdu=True),
     [(0x1F, 0x00), (0x21, 0x50), (0x22, 0x00), (0x23, 0x00), (0x20, 0xAF)],
     [(0x24, 0x74), (0x25, 0x60), (0x26, 0x00)]),
])
def test_lsm303d_registers(cfg, accel, mag):
    c = lsm303d.Lsm303dConfig(**cfg)
    assert c.accel_registers() == accel and c.mag_registers() == mag and c.registers() == accel + mag


def test_lsm303_dlh_magnetometer_registers_and_its_own_sensitivities():
    """The DLH shares the DLM's CRA/CRB codes (§2.2) but not its gains: 75 Hz = 0x18, ±1.9 G = 0x40, 795/710."""
    c = lsm303.MagConfig(odr_hz=75, range_gauss=1.9, chip="LSM303DLH")
    assert c.registers() == [(0x00, 0x18), (0x01, 0x40), (0x02, 0x00)]
    assert c.gauss_per_lsb == (1 / 795, 1 / 795, 1 / 710)
    assert lsm303.MagConfig(odr_hz=220, range_gauss=8.1).registers() == [(0x00, 0x1C), (0x01, 0xE0), (0x02, 0x00)]
