"""A whole unit on a FakeClock with a recording link, for fault-injection tests and the soak:
run it for simulated seconds (every tick it asks for), then read what it sent."""
from __future__ import annotations

from pymavlink.dialects.v20 import ardupilotmega as M

from ahrs.clock import FakeClock
from ahrs.drivers.minimu9 import open_board
from ahrs.sim.board import SimBoard
from ahrs.sim.errors import ErrorModel
from mavlink.unit import sensor_faults
from mavlink.unit.compose import UnitOptions, build_unit
from params.registry import Registry
from tests.mavlink.fuzzgen import MemLink


class Rig:
    def __init__(self, seed: int = 0, errors: ErrorModel | None = None, state_dir: str | None = None):
        self.clock = FakeClock(1000.0)
        self.sim = SimBoard(self.clock, errors=errors or ErrorModel.noise_only(), seed=seed)
        self.link = MemLink()
        self.service = build_unit(open_board(self.sim.bus, self.clock), self.clock, [self.link], Registry(),
                                  UnitOptions(state_dir=state_dir))
        if not hasattr(self.service, "sensor_faults"):
            sensor_faults.install(self.service)
        self.parser = M.MAVLink(None)
        self.parser.robust_parsing = True
        self.log: list[tuple[float, object]] = []     # (clock s, message) of everything sent

    def run(self, seconds: float) -> list[tuple[float, object]]:
        """Run for `seconds` of clock time; returns the messages sent meanwhile."""
        end = self.clock.now_s() + seconds
        mark = len(self.log)
        while self.clock.now_s() < end:
            nxt = self.service.tick()
            self._drain()
            self.clock.set(min(end, max(nxt, self.clock.now_s() + 1e-4)))
        self._drain()
        return self.log[mark:]

    def _drain(self) -> None:
        now = self.clock.now_s()
        for data in self.link.out:
            for m in self.parser.parse_buffer(data) or []:
                self.log.append((now, m))
        self.link.out.clear()


def of_type(msgs, name: str) -> list:
    return [m for _, m in msgs if m.get_type() == name]


def texts(msgs) -> list[str]:
    return [m.text for m in of_type(msgs, "STATUSTEXT")]
