"""`minimu-ahrs report`: a calibration report as PNG pictures, from a recording or the simulator.

    minimu-ahrs report --input cal.tlog --out DIR     # a log recorded with `serve --record`
    minimu-ahrs report --sim --out DIR                # a simulated, uncalibrated board

Writes DIR/mag_calibration.png (samples before, with the fitted ellipsoid, and after, in three
projections) and DIR/accel_calibration.png (the six still poses and their residuals), and prints
the fitted values. Needs the `plot` extra (matplotlib).
"""
from __future__ import annotations

import argparse
from pathlib import Path
import sys

NAME = "report"
HELP = "draw a calibration report (magnetometer ellipsoid, accelerometer poses) as PNG files"


def add_arguments(p: argparse.ArgumentParser) -> None:
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--input", metavar="FILE.tlog",
                     help="a log recorded with `serve --record` while turning the board through every direction "
                          "and resting it on each of its six faces")
    src.add_argument("--sim", action="store_true", help="use a simulated, uncalibrated MinIMU-9 instead")
    p.add_argument("--seed", type=int, default=0, help="simulator seed (with --sim)")
    p.add_argument("--out", required=True, metavar="DIR", help="directory for the PNG files")


def run(args: argparse.Namespace) -> int:
    from mavlink.tools.plots import require_matplotlib, save_accel_report, save_mag_report
    require_matplotlib()                      # fail before the work, with the install hint
    from mavlink.tools.calreport import build_report, samples_from_sim, samples_from_tlog
    if args.sim:
        print("simulating a tumbling board and six still faces ...", file=sys.stderr, flush=True)
        mag, acc = samples_from_sim(args.seed)
    else:
        mag, acc = samples_from_tlog(Path(args.input).read_bytes(), args.input)
    print(f"fitting {len(mag)} magnetometer and {len(acc)} accelerometer samples ...", file=sys.stderr, flush=True)
    report = build_report(mag, acc)
    out = Path(args.out)
    for path in (save_mag_report(report, out / "mag_calibration.png"),
                 save_accel_report(report, out / "accel_calibration.png")):
        print(f"wrote {path}")
    print("\n".join(report.summary()))
    return 0
