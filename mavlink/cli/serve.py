"""`minimu-ahrs serve`: run the unit (simulated board by default) and stream MAVLink."""
from __future__ import annotations

import argparse
import logging
import signal
import threading

from ahrs.clock import MonotonicClock
from params.registry import Registry

from ..links import open_link, parse_link
from ..unit import UnitOptions, build_unit

NAME = "serve"
HELP = "run the AHRS service and stream MAVLink to ground stations"
DEFAULT_LINK = "udpout:127.0.0.1:14550"
log = logging.getLogger("minimu-ahrs.serve")


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--imu", default="sim", metavar="SPEC",
                   help="the board: 'sim' (built-in simulated MinIMU-9 v1, the default) or /dev/i2c-N")
    p.add_argument("--mavlink", action="append", metavar="CONN",
                   help="a MAVLink link, repeatable: udpout:HOST:PORT, udpin:HOST:PORT, tcpin:HOST:PORT "
                        f"or DEVICE[,BAUD] (default {DEFAULT_LINK})")
    p.add_argument("--seed", type=int, default=0, help="simulator seed (with --imu sim)")
    p.add_argument("--record", metavar="FILE.tlog",
                   help="also record raw samples and outputs to a MAVLink telemetry log (replay it with "
                        "`minimu-ahrs replay --input FILE.tlog`, or read it with mavlogdump.py/MAVExplorer)")


def open_imu(spec: str, clock):
    """(board, sim_board or None) for an --imu spec."""
    from ahrs.drivers.minimu9 import open_board
    if spec == "sim" or spec.startswith("sim:"):
        from ahrs.sim.board import SimBoard
        version = spec.partition(":")[2] or "v1"
        sim = SimBoard(clock, version=version)
        return open_board(sim.bus, clock), sim
    from ahrs.bus import SMBus2Bus
    return open_board(SMBus2Bus(spec), clock), None


def run(args: argparse.Namespace) -> int:
    clock = MonotonicClock()
    registry = Registry()
    specs = [parse_link(text) for text in (args.mavlink or [DEFAULT_LINK])]
    board, _ = open_imu(args.imu, clock)
    log.info("board %s on %s: gyro %s, accel %s, mag %s", board.info.version, args.imu,
             board.info.gyro, board.info.accel, board.info.mag)
    links = [open_link(spec, clock) for spec in specs]
    service = build_unit(board, clock, links, registry, UnitOptions())
    if getattr(args, "record", None):
        from ..tlog import Recorder
        Recorder(service, args.record)
        log.warning("recording to %s", args.record)
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    log.warning("serving %s on %s", args.imu, ", ".join(str(link) for link in links))
    try:
        service.run(stop)
    except KeyboardInterrupt:
        pass
    finally:
        service.close()
        log.warning("stopped")
    return 0
