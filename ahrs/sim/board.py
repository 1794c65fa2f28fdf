"""A whole simulated MinIMU-9 v1: the three chips at the board's addresses on one SimI2CBus."""
from __future__ import annotations

from ..clock import Clock
from .bus import SimI2CBus
from .errors import ErrorModel
from .l3g import SimL3G4200D
from .lsm303 import SimLsm303DlmAccel, SimLsm303DlmMag
from .motion import Motion, demo_motion
from .world import World

VERSIONS = ("v1",)


class SimBoard:
    """`bus` is what the driver talks to; `world` holds the truth tests compare against."""

    def __init__(self, clock: Clock, motion: Motion | None = None, errors: ErrorModel | None = None,
                 seed: int = 0, version: str = "v1"):
        if version not in VERSIONS:
            raise ValueError(f"unknown simulated board {version!r}; choose one of {', '.join(VERSIONS)}")
        self.clock = clock
        self.version = version
        self.world = World(motion or demo_motion(), errors, seed, epoch_s=clock.now_s())
        self.gyro = SimL3G4200D(clock, self.world)
        self.accel = SimLsm303DlmAccel(clock, self.world)
        self.mag = SimLsm303DlmMag(clock, self.world)
        self.bus = SimI2CBus({0x69: self.gyro, 0x18: self.accel, 0x1E: self.mag}, name=f"sim:{version}")
