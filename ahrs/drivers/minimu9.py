"""MinIMU-9 board detection and the board object the service reads.

Detection decides by WHO_AM_I values, never by an ACK alone (reference/minimu9.md §1.3).
"""
from __future__ import annotations

from dataclasses import dataclass, field

from ..bus import I2CBus
from ..clock import Clock
from ..errors import BusError, SensorNotFound
from ..types import AccelSample, GyroSample, MagSample
from . import l3g, lsm303

L3G_ADDRS = (0x69, 0x68)          # L3G4200D SA0 high / low (§1.1)
DLM_ACCEL_ADDRS = (0x18, 0x19)    # SA0_A low on Pololu boards / high (§1.1)
DLM_MAG_ADDR = 0x1E


@dataclass
class Probe:
    """What one detection attempt saw: (address, register, value or error text) per probe."""
    bus: str
    seen: list[tuple[int, int, str]] = field(default_factory=list)

    def read(self, bus: I2CBus, addr: int, reg: int) -> int | None:
        try:
            value = bus.read(addr, reg, 1)[0]
        except BusError as err:
            self.seen.append((addr, reg, "no answer" if err.errno == 121 else str(err)))
            return None
        self.seen.append((addr, reg, f"0x{value:02X}"))
        return value

    def describe(self) -> str:
        return "; ".join(f"0x{a:02X} reg 0x{r:02X}: {v}" for a, r, v in self.seen)


@dataclass(frozen=True)
class BoardInfo:
    version: str                  # "v1", ...
    gyro: tuple[str, int]         # (chip, address)
    accel: tuple[str, int]
    mag: tuple[str, int]


def detect(bus: I2CBus) -> BoardInfo:
    """Find a MinIMU-9 on `bus`. Raises SensorNotFound naming the bus and every probe made."""
    probe = Probe(bus.name)
    gyro = None
    for addr in L3G_ADDRS:
        who = probe.read(bus, addr, l3g.Reg.WHO_AM_I)
        if who is not None and l3g.WHO_AM_I.get(who) == "L3G4200D":
            gyro = ("L3G4200D", addr)
            break
    accel = None
    for addr in DLM_ACCEL_ADDRS:
        if probe.read(bus, addr, lsm303.AccelReg.CTRL_REG1_A) is not None:
            accel = ("LSM303DLM", addr)
            break
    mag_who = probe.read(bus, DLM_MAG_ADDR, lsm303.MagReg.WHO_AM_I_M)
    mag = ("LSM303DLM", DLM_MAG_ADDR) if mag_who == lsm303.WHO_AM_I_M_DLM else None
    if gyro and accel and mag:
        return BoardInfo("v1", gyro, accel, mag)
    missing = [n for n, v in (("gyroscope", gyro), ("accelerometer", accel), ("magnetometer", mag)) if not v]
    raise SensorNotFound(f"no MinIMU-9 on {bus.name}: {', '.join(missing)} not found "
                         f"(probed {probe.describe()})")


class MinImu9:
    """The three sensors of one board, configured as SPEC §1; `read_*` return only new data."""

    def __init__(self, bus: I2CBus, clock: Clock, info: BoardInfo):
        self.bus, self.info = bus, info
        self.gyro = l3g.L3gGyro(bus, info.gyro[1], clock)
        self.accel = lsm303.Lsm303Accel(bus, info.accel[1], clock)
        self.mag = lsm303.Lsm303Mag(bus, info.mag[1], clock)

    @property
    def rates_hz(self) -> dict[str, float]:
        return {"gyro": self.gyro.config.odr_hz, "accel": self.accel.config.odr_hz,
                "mag": self.mag.config.odr_hz}

    def configure(self) -> None:
        self.accel.configure()
        self.mag.configure()
        self.gyro.configure()

    def read_gyro(self) -> list[GyroSample]:
        return self.gyro.read()

    def read_accel(self) -> AccelSample | None:
        return self.accel.read()

    def read_mag(self) -> MagSample | None:
        return self.mag.read()


def open_board(bus: I2CBus, clock: Clock) -> MinImu9:
    board = MinImu9(bus, clock, detect(bus))
    board.configure()
    return board
