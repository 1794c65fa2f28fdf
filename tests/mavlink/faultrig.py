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


class GcsRig(Rig):
    """A Rig whose board is held by the simulated person (`serve --imu sim`'s wiring) and that a
    ground station talks to: `command(...)` and `ack(...)` go in through the service's receive path
    (decode, addressing, dispatch), as if they came on the link."""

    def __init__(self, seed: int = 0, version: str = "v1", errors: ErrorModel | None = None):
        from ahrs.sim.operator import Person
        self.clock = FakeClock(1000.0)
        self.sim = SimBoard(self.clock, errors=errors if errors is not None else ErrorModel.datasheet(seed),
                            seed=seed, version=version)
        self.link = MemLink()
        self.service = build_unit(open_board(self.sim.bus, self.clock), self.clock, [self.link], Registry(),
                                  UnitOptions())
        self.person = Person(self.sim.operator(), seed=seed)
        self.service.calibrator.prompt_listeners.append(self.person.on_prompt)
        self.parser = M.MAVLink(None)
        self.parser.robust_parsing = True
        self.gcs = M.MAVLink(None, srcSystem=255, srcComponent=190)
        self.log = []

    def _send(self, msg) -> None:
        self.service.receive(self.service.links[0], ("gcs", 1), msg.pack(self.gcs))

    def command(self, command: int, *params: float) -> None:
        p = (list(params) + [0.0] * 7)[:7]
        self._send(M.MAVLink_command_long_message(1, 1, command, 0, *p))

    def ack(self, command: int, result: int = 1) -> None:
        self._send(M.MAVLink_command_ack_message(command, result, 0, 0, 1, 1))

    def run_until(self, pred, limit_s: float, step_s: float = 0.5):
        """Run until `pred(messages so far)` holds; returns the messages (fails after `limit_s`)."""
        out = []
        end = self.clock.now_s() + limit_s
        while self.clock.now_s() < end:
            out += self.run(step_s)
            if pred(out):
                return out
        raise AssertionError(f"not done within {limit_s} s of simulated time; said: {texts(out)[-8:]}")
