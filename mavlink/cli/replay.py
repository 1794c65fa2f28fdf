"""`minimu-ahrs replay`: run a recorded CSV or tlog through a filter and write the orientation.

    minimu-ahrs replay --input IN.csv|IN.tlog --output OUT.csv [--params FILE.parm]
                       [--filter NAME] [--set KEY=VALUE ...]

Which calibration and filter: a tlog replays with the parameters the unit recorded at its start
(so the replay reproduces the unit's estimate); `--params` overlays a .parm file on them (a new
calibration or filter tuning); `--no-log-params` starts from the defaults instead. A CSV uses the
defaults plus `--params`; without any parameters its values go to the filter unchanged (the BROAD
scoring contract). `--filter` and `--set` override the filter the parameters choose.

The formats are described in `ahrs.replay`. The output is written to a temporary file next to
OUT.csv and renamed when the whole input was read, so a malformed input leaves no partial output.
"""
from __future__ import annotations

import argparse
import os
from pathlib import Path
import tempfile

from ahrs.fusion.base import DEFAULT_FILTER, FILTER_NAMES, make_filter
from ahrs.replay import replay

NAME = "replay"
HELP = "replay a recorded CSV (t,gx,gy,gz,ax,ay,az,mx,my,mz) through a filter into t,qw,qx,qy,qz"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--input", required=True,
                        help="input CSV (use - for stdin), or a telemetry log recorded by `serve --record FILE.tlog`")
    parser.add_argument("--output", required=True, help="output CSV (use - for stdout)")
    parser.add_argument("--filter", default=None, choices=FILTER_NAMES,
                        help=f"orientation filter (default: as the parameters say, else {DEFAULT_FILTER})")
    parser.add_argument("--params", metavar="FILE.parm",
                        help="parameter values (calibration, filter tuning) to replay with, in the .parm "
                             "format of `minimu-ahrs params export` and MAVProxy")
    parser.add_argument("--no-log-params", action="store_true",
                        help="with a tlog: ignore the parameters it recorded")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="override one filter setting (float, int or true/false); repeatable")


def _parse_settings(pairs: list[str]) -> dict[str, object]:
    settings: dict[str, object] = {}
    for pair in pairs:
        key, sep, text = pair.partition("=")
        if not sep or not key:
            raise ValueError(f"--set expects KEY=VALUE, got {pair!r}")
        low = text.strip().lower()
        if low in ("true", "false"):
            settings[key.strip()] = low == "true"
        else:
            try:
                settings[key.strip()] = int(text)
            except ValueError:
                settings[key.strip()] = float(text)
    return settings


def _require_samples(rows: int, source_name: str, tlog: bool) -> None:
    """A replay of nothing is a failure (exit 1), not an empty CSV."""
    if rows == 0:
        hint = (" (a log from `minimu-ahrs serve --record` holds one HIGHRES_IMU per raw sample; "
                "a ground station's log, e.g. MAVProxy's, holds none)") if tlog else ""
        raise ValueError(f"{source_name}: no sensor samples to replay{hint}")


def _settings_class(name: str):
    from ahrs.fusion.paper import PaperSettings
    from ahrs.fusion.quaternion import QuaternionSettings
    return {"paper": PaperSettings, "quaternion": QuaternionSettings}.get(name)


def check_settings(name: str, overrides: dict[str, object]) -> None:
    """--set keys must be settings of the filter used; the message lists the ones it has."""
    import dataclasses
    cls = _settings_class(name)
    if cls is None or not overrides:
        return
    known = [f.name for f in dataclasses.fields(cls)]
    unknown = sorted(set(overrides) - set(known))
    if unknown:
        from mavlink.cli.argtypes import UsageError
        raise UsageError(f"--set {', '.join(unknown)}: not a setting of the {name} filter; its settings: "
                         f"{', '.join(known)}")


def _is_tlog(path: str) -> bool:
    from mavlink.protocol.tlog import is_tlog
    return is_tlog(path)


def _tlog_source(path: str):
    """The log's raw samples as replay CSV lines; progress on stderr for long logs at a terminal."""
    import sys

    from mavlink.cli.progress import Progress
    from mavlink.protocol.tlog import csv_lines
    data = Path(path).read_bytes()
    bar = Progress(f"replay {Path(path).name}", sys.stderr)
    yield from csv_lines(data, path, bar.update)
    bar.done()


def _parameter_values(args: argparse.Namespace, tlog: bool) -> dict[str, float]:
    """Recorded values (tlog), then the --params file on top; empty when neither applies."""
    import logging
    log = logging.getLogger("minimu-ahrs.replay")
    values: dict[str, float] = {}
    if tlog and not args.no_log_params:
        from mavlink.protocol.tlog import recorded_params
        values.update(recorded_params(Path(args.input).read_bytes(), args.input))
        log.info("%s: replaying with the %d parameters it recorded", args.input, len(values))
    if args.params:
        from params.parm import parse_parm
        parsed = parse_parm(Path(args.params).read_text(encoding="utf-8"))
        if parsed.problems:
            raise ValueError(f"{args.params}: " + "; ".join(parsed.problems))
        values.update(parsed.values)
        log.info("%s: %d parameter values loaded", args.params, len(parsed.values))
    return values


def _filter_and_models(args: argparse.Namespace, values: dict[str, float]):
    """(filter, models or None) from the parameter values and the command line's overrides."""
    try:
        overrides = _parse_settings(args.set)
    except ValueError as err:
        from mavlink.cli.argtypes import UsageError
        raise UsageError(str(err)) from None
    if not values:
        check_settings(args.filter or DEFAULT_FILTER, overrides)
        return make_filter(args.filter or DEFAULT_FILTER, **overrides), None
    from mavlink.unit import settings
    from params.registry import Registry
    registry = Registry()
    known = {k: v for k, v in values.items() if k in registry}
    registry.set_many(known, notify=False)          # refuses (ParamError) an out-of-range value
    name, filter_settings = settings.filter_spec(registry)
    if args.filter and args.filter != name:
        name, filter_settings = args.filter, {}
    check_settings(name, overrides)
    return make_filter(name, **{**filter_settings, **overrides}), settings.sensor_models(registry)


def run(args: argparse.Namespace) -> int:
    import sys
    tlog = args.input != "-" and _is_tlog(args.input)
    filt, models = _filter_and_models(args, _parameter_values(args, tlog))
    if args.input == "-":
        source, source_name = sys.stdin, "<stdin>"
    elif tlog:
        source, source_name = _tlog_source(args.input), args.input
    else:
        source, source_name = open(args.input, encoding="utf-8", newline=""), args.input
    try:
        if args.output == "-":
            _require_samples(replay(filt, source, sys.stdout, source_name, models), source_name, tlog)
            return 0
        out_path = Path(args.output)
        tmp = None
        try:
            fd, tmp = tempfile.mkstemp(prefix=out_path.name + ".", suffix=".tmp", dir=out_path.parent or ".")
            with os.fdopen(fd, "w", encoding="utf-8", newline="") as sink:
                rows = replay(filt, source, sink, source_name, models)
            _require_samples(rows, source_name, tlog)
            os.replace(tmp, out_path)
        except BaseException as err:
            if tmp is not None:
                Path(tmp).unlink(missing_ok=True)
            if isinstance(err, OSError) and err.strerror:     # name the user's file, not our temporary
                raise type(err)(err.errno, err.strerror, str(out_path)) from None
            raise
    finally:
        if source is not sys.stdin:
            source.close()
    return 0


def main(argv: list[str] | None = None) -> int:
    """Stand-alone entry, `python -m mavlink.cli.replay ...`: the same command without the others."""
    import logging
    import sys
    parser = argparse.ArgumentParser(prog="minimu-ahrs replay", description=HELP)
    add_arguments(parser)
    args = parser.parse_args(argv)
    try:
        return run(args)
    except Exception as err:  # same mapping as mavlink.cli.main: message, exit status 1
        logging.getLogger("minimu-ahrs").error("%s", err)
        print(f"minimu-ahrs replay: error: {err}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    raise SystemExit(main())
