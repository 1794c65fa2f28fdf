"""A whole simulated MinIMU-9 (v0, v1, v2, v3, v5, v6): its chips at the board's addresses on
one SimI2CBus (addresses per reference/minimu9.md §1.1), reading one World.

    sim = SimBoard(clock, version="v5", seed=3)
    sim.faults("mag").nack_rate = 0.1          # per-chip fault switches (ahrs.sim.chip.ChipFaults)
    op = sim.operator()                        # a simulated person moving the board
"""
from __future__ import annotations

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
                 seed: int = 0, version: str = "v1"):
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
        self.bus = SimI2CBus(dict(self.chips), name=f"sim:{version}")
        self._operator: Operator | None = None

    def chip(self, role: str) -> SimChip:
        if role not in ROLES:
            raise ValueError(f"role must be one of {', '.join(ROLES)}, not {role!r}")
        return getattr(self, role)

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
