"""A whole simulated MinIMU-9 (v0, v1, v2, v3, v5, v6): its chips at the board's addresses on
one SimI2CBus (addresses per reference/minimu9.md §1.1), reading one World.

    sim = SimBoard(clock, version="v5", seed=3)
    sim.faults("mag").nack_rate = 0.1          # per-chip fault switches (ahrs.sim.chip.ChipFaults)
    op = sim.operator()                        # a simulated person moving the board

True output rates (ahrs.sim.chip "True output rate"): every chip instance runs off its nominal
rate by its own oscillator error, a fraction. `rate_tolerance=0.03` draws each chip's error
uniformly in ±3 % from `seed` (the same seed, the same board); `rate_errors={"gyro": 0.03}` fixes
the chip doing that role (it wins over the draw; one chip doing two roles takes the first given).
Read or change them at any time with `sim.rate_error(role)` / `sim.set_rate_error(role, e)`;
`sim.true_odr_hz(role)` is the rate its samples come at now.

`i2c_hz=400e3` (with a FakeClock) makes every bus transaction take its time on the wire
(ahrs.sim.bus), so samples can arrive in the middle of a driver's read, as on a real bus.
"""
from __future__ import annotations

import random
from typing import Mapping

from ..clock import Clock
from .bus import SimI2CBus
from .chip import ChipFaults, SimChip
from .errors import ErrorModel
from .l3g import SimL3G4200D, SimL3GD20, SimL3GD20H
from .lis3mdl import SimLis3mdl
from .lsm303 import (SimLsm303DlhAccel, SimLsm303DlhcAccel, SimLsm303DlhcMag, SimLsm303DlhMag, SimLsm303DlmAccel,
                     SimLsm303DlmMag)
from .lsm303d import SimLsm303D
from .lsm6 import SimLsm6ds33, SimLsm6dso
from .motion import Motion, demo_motion
from .operator import Operator
from .world import World

# version -> (gyro class, address), (accel class, address), (mag class, address); a class that
# appears twice is one chip (LSM303D: accel + mag; LSM6: gyro + accel).
LAYOUTS = {
    "v0": ((SimL3G4200D, 0x69), (SimLsm303DlhAccel, 0x18), (SimLsm303DlhMag, 0x1E)),
    "v1": ((SimL3G4200D, 0x69), (SimLsm303DlmAccel, 0x18), (SimLsm303DlmMag, 0x1E)),
    "v2": ((SimL3GD20, 0x6B), (SimLsm303DlhcAccel, 0x19), (SimLsm303DlhcMag, 0x1E)),
    "v3": ((SimL3GD20H, 0x6B), (SimLsm303D, 0x1D), (SimLsm303D, 0x1D)),
    "v5": ((SimLsm6ds33, 0x6B), (SimLsm6ds33, 0x6B), (SimLis3mdl, 0x1E)),
    "v6": ((SimLsm6dso, 0x6B), (SimLsm6dso, 0x6B), (SimLis3mdl, 0x1E)),
}
VERSIONS = tuple(LAYOUTS)
ROLES = ("gyro", "accel", "mag")


class SimBoard:
    """`bus` is what the driver talks to; `world` holds the truth tests compare against.

    `gyro`, `accel`, `mag` are the chip objects for each role (the same object where one chip
    does two jobs); `chips` maps address → chip. Fault generators are seeded from `seed`.
    """

    def __init__(self, clock: Clock, motion: Motion | None = None, errors: ErrorModel | None = None,
                 seed: int = 0, version: str = "v1", rate_errors: Mapping[str, float] | None = None,
                 rate_tolerance: float = 0.0, i2c_hz: float = 0.0):
        if version not in LAYOUTS:
            raise ValueError(f"unknown simulated board {version!r}; choose one of {', '.join(VERSIONS)}")
        self.clock = clock
        self.version = version
        self.world = World(motion or demo_motion(), errors, seed, epoch_s=clock.now_s())
        self.chips: dict[int, SimChip] = {}
        roles = []
        for i, (cls, addr) in enumerate(LAYOUTS[version]):
            chip = self.chips.get(addr)
            if chip is None or type(chip) is not cls:
                chip = cls(clock, self.world, seed=seed * 7919 + 101 * (i + 1))
                self.chips[addr] = chip
            roles.append(chip)
        self.gyro, self.accel, self.mag = roles
        self._draw_rate_errors(seed, dict(rate_errors or {}), rate_tolerance)
        self.bus = SimI2CBus(dict(self.chips), name=f"sim:{version}", clock=clock, bit_rate_hz=i2c_hz)
        self._operator: Operator | None = None

    def chip(self, role: str) -> SimChip:
        if role not in ROLES:
            raise ValueError(f"role must be one of {', '.join(ROLES)}, not {role!r}")
        return getattr(self, role)

    def _draw_rate_errors(self, seed: int, given: dict[str, float], tolerance: float) -> None:
        if not 0.0 <= tolerance < 0.5:
            raise ValueError(f"rate_tolerance is a fraction in [0, 0.5), not {tolerance!r}")
        unknown = set(given) - set(ROLES)
        if unknown:
            raise ValueError(f"rate_errors roles must be among {', '.join(ROLES)}, not {sorted(unknown)}")
        rng = random.Random(f"rate:{seed}")
        for addr in sorted(self.chips):
            chip = self.chips[addr]
            drawn = rng.uniform(-tolerance, tolerance)          # drawn for every chip: stable seeds
            fixed = [given[r] for r in ROLES if r in given and self.chip(r) is chip]
            chip.rate_error = float(fixed[0]) if fixed else drawn

    def rate_error(self, role: str) -> float:
        """The oscillator error (fraction) of the chip doing `role`."""
        return self.chip(role).rate_error

    def set_rate_error(self, role: str, error: float) -> None:
        """Set the oscillator error of the chip doing `role` (both roles of a shared chip)."""
        self.chip(role).rate_error = float(error)

    def true_odr_hz(self, role: str) -> float | None:
        """The true rate of `role`'s samples now (None while that sensor is powered down)."""
        chip = self.chip(role)
        stream = getattr(chip, role, None) or chip.streams[0]
        chip.refresh()
        return stream.true_odr_hz

    def faults(self, role: str) -> ChipFaults:
        """The fault switches of the chip doing `role` ("gyro", "accel" or "mag")."""
        return self.chip(role).faults

    def clear_faults(self) -> None:
        for chip in self.chips.values():
            chip.faults.clear()

    def operator(self) -> Operator:
        """The simulated operator (created on first use; it takes over `world.motion` from now)."""
        if self._operator is None:
            self._operator = Operator(self.clock, self.world)
        return self._operator
