"""What the simulated silicon does beyond its register map: true output rates, torn reads with
BDU off, the DLx magnetometer's read lock, brown-outs and the turn-on time (issue 16 part 2).

Real drivers read the simulator through the bus seam; the clock is a FakeClock.
"""
from __future__ import annotations

import pytest

from ahrs.clock import FakeClock
from ahrs.drivers.minimu9 import open_board
from ahrs.sim.board import ROLES, VERSIONS, SimBoard
from ahrs.sim.motion import Still


def count_gyro(clock, board, seconds, dt_s=0.002):
    n = 0
    for _ in range(int(round(seconds / dt_s))):
        clock.advance(dt_s)
        n += len(board.read_gyro())
    return n


@pytest.mark.parametrize("version", VERSIONS)
def test_a_chip_runs_at_its_true_rate_not_the_nominal_one(version):
    clock = FakeClock(1.0)
    sim = SimBoard(clock, Still(), version=version, rate_errors={"gyro": 0.03})
    board = open_board(sim.bus, clock)
    count_gyro(clock, board, 0.1)
    nominal = board.rates_hz["gyro"]
    actual = 0.947 if version == "v3" else 1.0          # the L3GD20H's "100 Hz" is 94.7 Hz
    assert sim.true_odr_hz("gyro") == pytest.approx(nominal * actual * 1.03)
    n = count_gyro(clock, board, 4.0)
    assert abs(n - 4.0 * nominal * actual * 1.03) <= 2


def test_rate_errors_are_drawn_per_chip_from_the_seed_within_the_tolerance():
    def errors(seed):
        sim = SimBoard(FakeClock(), version="v1", seed=seed, rate_tolerance=0.03)
        return [sim.rate_error(r) for r in ROLES]
    a = errors(7)
    assert a == errors(7) and a != errors(8)
    assert all(abs(e) <= 0.03 for e in a) and len(set(a)) == 3
    shared = SimBoard(FakeClock(), version="v5", seed=7, rate_tolerance=0.03)
    assert shared.rate_error("gyro") == shared.rate_error("accel")       # one LSM6, one oscillator
    shared.set_rate_error("accel", -0.02)
    assert shared.rate_error("gyro") == -0.02
    with pytest.raises(ValueError):
        SimBoard(FakeClock(), rate_errors={"baro": 0.01})


def poll_all(clock, board, seconds, dt_s=0.005):
    out = {"gyro": [], "accel": [], "mag": []}
    for _ in range(int(round(seconds / dt_s))):
        clock.advance(dt_s)
        out["gyro"] += board.read_gyro()
        for name, fn in (("accel", board.read_accel), ("mag", board.read_mag)):
            got = fn()
            if got is not None:
                out[name].append(got)
    return out


@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("role", ROLES)
def test_a_silent_reset_is_found_and_the_whole_chip_configured_again_within_a_second(version, role):
    clock = FakeClock(1.0)
    sim = SimBoard(clock, Still(), version=version)
    board = open_board(sim.bus, clock)
    poll_all(clock, board, 0.3)
    t_reset = clock.now_s()
    sim.faults(role).brown_out()                     # registers back to power-on values, no bus error
    assert sim.chip(role).regs != bytearray(256)
    poll_all(clock, board, 1.0)
    shared = [r for r in ROLES if sim.chip(r) is sim.chip(role)]
    for r in ROLES:
        h = board.health[r]
        if r in shared:
            assert h.reconfigured == 1 and h.reconfigured_at_s - t_reset <= 1.0, r
        else:
            assert h.reconfigured == 0, r
    after = poll_all(clock, board, 0.5)
    assert all(after[r] for r in ROLES), {r: len(v) for r, v in after.items()}
