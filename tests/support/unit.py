"""Run a real service (simulated board, real sockets) in a background thread, and talk to it
with real pymavlink. Nothing here sleeps: waits are deadlines on real traffic (tests.support.recv)."""
from __future__ import annotations

from contextlib import contextmanager
import os
import threading

from pymavlink import mavutil  # noqa: E402

from tests.support.rates import rate_hz  # noqa: F401  (re-exported: the one rate helper)
from tests.support.recv import collect, recv_match_until, wait_ack  # noqa: F401

from ahrs.clock import MonotonicClock  # noqa: E402
from ahrs.drivers.minimu9 import open_board  # noqa: E402
from ahrs.sim.board import SimBoard  # noqa: E402
from mavlink.protocol.links import open_link, parse_link  # noqa: E402
from mavlink.unit.compose import UnitOptions, build_unit  # noqa: E402
from mavlink.unit.service import Service  # noqa: E402
from params.registry import Registry  # noqa: E402

os.environ.setdefault("MAVLINK20", "1")



class RunningUnit:
    def __init__(self, service: Service, sim: SimBoard, thread: threading.Thread, stop: threading.Event):
        self.service, self.sim, self.thread, self.stop = service, sim, thread, stop

    @property
    def clock(self):
        return self.service.clock

    def link_port(self, i: int = 0) -> int:
        return self.service.links[i].link.port

    def stream_hz(self, name: str, link: int = 0) -> float | None:
        """The rate the unit's stream scheduler holds for `name` on link `link` (None: off).
        Over real sockets tests check this plus arrival; exact rates are fake-clock tests."""
        return self.service.links[link].streams.rates_hz().get(name)


@contextmanager
def running_unit(link_specs: list[str], motion=None, errors=None, registry: Registry | None = None,
                 seed: int = 0, options: UnitOptions | None = None):
    """A service on a simulated v1 board serving `link_specs`; stopped and closed on exit."""
    clock = MonotonicClock()
    sim = SimBoard(clock, motion=motion, errors=errors, seed=seed)
    board = open_board(sim.bus, clock)
    links = [open_link(parse_link(s), clock) for s in link_specs]
    service = build_unit(board, clock, links, registry or Registry(), options)
    stop = threading.Event()
    thread = threading.Thread(target=service.run, args=(stop,), daemon=True)
    thread.start()
    try:
        yield RunningUnit(service, sim, thread, stop)
    finally:
        stop.set()
        thread.join(timeout=5)
        service.close()


def gcs_listening() -> mavutil.mavfile:
    """A ground station listening on a free UDP port (the unit sends udpout to it)."""
    return mavutil.mavlink_connection("udpin:127.0.0.1:0", source_system=255, source_component=190)


def gcs_port(conn: mavutil.mavfile) -> int:
    return conn.port.getsockname()[1]


def gcs_to(port: int) -> mavutil.mavfile:
    """A client that talks to a unit's udpin port; it must speak first (a heartbeat)."""
    conn = mavutil.mavlink_connection(f"udpout:127.0.0.1:{port}", source_system=255, source_component=190)
    conn.mav.heartbeat_send(mavutil.mavlink.MAV_TYPE_GCS, mavutil.mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0)
    return conn


NAN = float("nan")


def send_command(conn: mavutil.mavfile, command: int, *params: float, target: tuple[int, int] = (1, 1),
                 confirmation: int = 0) -> None:
    """COMMAND_LONG with up to 7 params; the rest are NaN ("not set"), as MAVSDK sends them."""
    p = list(params) + [NAN] * (7 - len(params))
    conn.mav.command_long_send(target[0], target[1], command, confirmation, *p)
