"""`minimu-ahrs probe`: say which MinIMU-9 is on which I2C bus, or exactly why none is.

    minimu-ahrs probe                      # every /dev/i2c-*
    minimu-ahrs probe --bus /dev/i2c-1     # one bus
    minimu-ahrs probe --bus sim:v5         # the simulator

For each bus it prints the chips, addresses and WHO_AM_I values seen and the board version it
concludes (ahrs.drivers.minimu9.detect). Exit status 0 when a board was found, 1 when not.
"""
from __future__ import annotations

import argparse
import glob
import re
import sys
from typing import TextIO

from ahrs.bus import SMBus2Bus
from ahrs.clock import FakeClock
from ahrs.drivers.minimu9 import GYRO_WHO_AM_I, MAG_WHO_AM_I, VERSIONS, detect
from ahrs.errors import BusError, SensorNotFound

NAME = "probe"
HELP = "find the MinIMU-9: chips, addresses, WHO_AM_I values and the board version"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--bus", action="append", metavar="BUS",
                        help="/dev/i2c-N (or N), or sim:v0..sim:v6; repeatable (default: every /dev/i2c-*)")
    parser.add_argument("--version", choices=tuple(VERSIONS), help="check for this version instead of detecting")


def _buses(pattern: str = "/dev/i2c-*") -> list[str]:
    def key(path: str):
        m = re.search(r"(\d+)$", path)
        return (int(m.group(1)) if m else 1 << 30, path)
    return sorted(glob.glob(pattern), key=key)


def _open(spec: str):
    """(bus, closer) for a --bus spec."""
    text = spec.strip()
    if text == "sim" or text.startswith("sim:"):
        from ahrs.sim.board import VERSIONS as SIM_VERSIONS, SimBoard
        version = text.partition(":")[2] or "v1"
        if version not in SIM_VERSIONS:
            raise ValueError(f"unknown simulated board {version!r}; choose one of {', '.join(SIM_VERSIONS)}")
        return SimBoard(FakeClock(), version=version).bus, (lambda: None)
    path = f"/dev/i2c-{text}" if text.isdigit() else text
    bus = SMBus2Bus(path)
    return bus, bus.close


def _meaning(addr: int, reg: int, value: str) -> str:
    if reg != 0x0F or not value.startswith("0x") or " " in value:
        return ""
    v = int(value, 16)
    name = GYRO_WHO_AM_I.get(v) or MAG_WHO_AM_I.get(v) or {0x32: "LSM303DLM/DLH accel", 0x33: "LSM303DLHC accel"}.get(v)
    return f"  ({name})" if name else ""


def probe_bus(spec: str, version: str | None, out: TextIO) -> bool:
    """Probe one bus, write the findings to `out`; True if a board was found."""
    try:
        bus, close = _open(spec)
    except BusError as err:
        out.write(f"{spec}: cannot open: {err}\n")
        return False
    try:
        try:
            info = detect(bus, version)
        except SensorNotFound as err:
            out.write(f"{spec}: no MinIMU-9 found.\n  {err}\n")
            return False
        out.write(f"{spec}: {info.describe()}\n")
        for addr, reg, value in info.probes:
            out.write(f"  0x{addr:02X} register 0x{reg:02X}: {value}{_meaning(addr, reg, value)}\n")
        return True
    finally:
        close()


def run(args: argparse.Namespace, out: TextIO | None = None) -> int:
    out = out or sys.stdout
    specs = args.bus or _buses()
    if not specs:
        out.write("no I2C bus found: there is no /dev/i2c-* device. Enable I2C (Raspberry Pi: "
                  "`sudo raspi-config` → Interface Options → I2C, or dtparam=i2c_arm=on in config.txt), "
                  "load the i2c-dev module (`sudo modprobe i2c-dev`), or use --bus sim:v1.\n")
        return 1
    found = [probe_bus(spec, args.version, out) for spec in specs]
    return 0 if any(found) else 1


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="minimu-ahrs probe", description=HELP)
    add_arguments(parser)
    return run(parser.parse_args(argv))


if __name__ == "__main__":
    raise SystemExit(main())
