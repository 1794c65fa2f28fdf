"""The simulated MinIMU-9: truth motion, an error model, register-level chips behind the bus seam.

Imported only by tests, benchmarks and `--imu sim`. A second witness for the drivers: its
register facts are written from the datasheets (section cited beside each) and it imports nothing
from `ahrs.drivers` (tests/test_layering.py). Beyond the register map it models what real silicon
does (chip.py, board.py): each chip's true output rate off nominal (seeded), torn reads when BDU is
off, the DLx magnetometer's read lock, brown-outs back to power-on registers without a bus error,
the turn-on time after power-up, FIFOs (L3G, LSM6).
"""
