"""The simulated I2C bus takes the wire's time when asked (ahrs.sim.bus): 9 clocks a byte (UM10204
§3.1), address and register before the chip is read, the data after, so a chip sees the instant
its data bytes start, and samples can arrive between two transactions of one driver read."""
from __future__ import annotations

import pytest

from ahrs.clock import FakeClock
from ahrs.sim.board import SimBoard

WHO_AM_I = 0x0F


@pytest.mark.parametrize("hz", [100e3, 400e3])
def test_a_read_takes_nine_clocks_a_byte_on_the_wire(hz):
    clock = FakeClock(10.0)
    sim = SimBoard(clock, version="v5", i2c_hz=hz)
    t0 = clock.now_s()
    assert sim.bus.read(0x6B, WHO_AM_I, 1) == bytes([0x69])          # LSM6DS33 WHO_AM_I
    assert clock.now_s() - t0 == pytest.approx(9 * (3 + 1) / hz)
    t1 = clock.now_s()
    sim.bus.read(0x6B, 0x22 | 0x80, 12)                               # a 12-byte burst
    assert clock.now_s() - t1 == pytest.approx(9 * (3 + 12) / hz)
    t2 = clock.now_s()
    sim.bus.write(0x6B, 0x10, b"\x40")
    assert clock.now_s() - t2 == pytest.approx(9 * (2 + 1) / hz)


def test_without_a_bit_rate_the_bus_takes_no_time():
    clock = FakeClock(10.0)
    sim = SimBoard(clock, version="v5")
    sim.bus.read(0x6B, WHO_AM_I, 1)
    assert clock.now_s() == 10.0
