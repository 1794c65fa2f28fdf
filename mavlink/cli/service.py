"""`minimu-ahrs service print|install|uninstall`: run the unit as a systemd service.

The unit restarts on failure (not on a usage error, exit 2, which a restart cannot fix), keeps its
parameters in systemd's state directory (/var/lib/minimu-ahrs), reads /etc/minimu-ahrs/config.toml
if present, and logs to the journal (`journalctl -u minimu-ahrs -f`).

`print` writes the unit to stdout; `install` writes it to /etc/systemd/system (or --unit-dir), then
reloads systemd and enables and starts it; `--dry-run` shows every step and changes nothing.
"""
from __future__ import annotations

import argparse
from dataclasses import dataclass
import getpass
import grp
import logging
import os
from pathlib import Path
import shlex
import shutil
import subprocess
import sys

from mavlink.cli import argtypes

NAME = "service"
HELP = "install, remove or print the systemd unit that runs `minimu-ahrs serve` at boot"
UNIT_NAME = "minimu-ahrs.service"
UNIT_DIR = Path("/etc/systemd/system")
STATE_DIR = "/var/lib/minimu-ahrs"           # what StateDirectory=minimu-ahrs gives
SYSTEM_CONFIG = Path("/etc/minimu-ahrs/config.toml")
DEVICE_GROUPS = ("i2c", "dialout")           # /dev/i2c-* and serial ports, where they exist
log = logging.getLogger("minimu-ahrs.service")


@dataclass(frozen=True)
class UnitSpec:
    exec_argv: tuple[str, ...]               # the command that runs the unit (absolute program path)
    user: str | None = None                  # None: root
    groups: tuple[str, ...] = ()

    def render(self) -> str:
        lines = [
            "# Written by `minimu-ahrs service install`; change it with that command, or use",
            "# `systemctl edit minimu-ahrs` for local overrides.",
            "[Unit]",
            "Description=MinIMU-9 MAVLink attitude/heading reference (minimu-ahrs)",
            "Documentation=man:systemd.service(5)",
            "Wants=network-online.target",
            "After=network-online.target",
            "",
            "[Service]",
            "Type=simple",
            f"ExecStart={' '.join(shlex.quote(a) for a in self.exec_argv)}",
            "Restart=on-failure",
            "RestartSec=2s",
            "# Exit 2 is a usage or configuration error: restarting cannot fix it.",
            "RestartPreventExitStatus=2",
            "StateDirectory=minimu-ahrs",
            "ConfigurationDirectory=minimu-ahrs",
            "StandardOutput=journal",
            "StandardError=journal",
            "SyslogIdentifier=minimu-ahrs",
            "Environment=PYTHONUNBUFFERED=1",
        ]
        if self.user and self.user != "root":
            lines.append(f"User={self.user}")
        if self.groups:
            lines.append(f"SupplementaryGroups={' '.join(self.groups)}")
        lines += ["", "[Install]", "WantedBy=multi-user.target", ""]
        return "\n".join(lines)


def default_exec_argv(extra: list[str]) -> tuple[str, ...]:
    """This very installation, by absolute path, so the unit runs what was tested (a venv too)."""
    script = Path(sys.executable).with_name("minimu-ahrs")
    argv = [str(script)] if script.is_file() else [sys.executable, "-m", "mavlink"]
    if SYSTEM_CONFIG.is_file():
        argv += ["--config", str(SYSTEM_CONFIG)]
    return tuple(argv + ["serve", *serve_state_args(), *extra])


def serve_state_args() -> list[str]:
    """`--state-dir /var/lib/minimu-ahrs` if this version of serve can keep its parameters there."""
    from mavlink.cli import serve
    parser = argparse.ArgumentParser()
    serve.add_arguments(parser)
    has_state = any("--state-dir" in a.option_strings for a in parser._actions)
    return ["--state-dir", STATE_DIR] if has_state else []


def existing_groups(names: tuple[str, ...] = DEVICE_GROUPS) -> tuple[str, ...]:
    out = []
    for name in names:
        try:
            grp.getgrnam(name)
        except KeyError:
            continue
        out.append(name)
    return tuple(out)


def default_user() -> str:
    """The user who ran sudo, else the current user: their venv and home are readable to them."""
    return os.environ.get("SUDO_USER") or getpass.getuser()


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("action", choices=("print", "install", "uninstall"),
                   help="print: write the unit to stdout; install: write it, enable and start it; "
                        "uninstall: stop, disable and remove it")
    p.add_argument("--imu", type=argtypes.imu, metavar="SPEC", help="passed to serve in the unit, e.g. /dev/i2c-1")
    p.add_argument("--mavlink", action="append", type=argtypes.link, metavar="CONN",
                   help="passed to serve in the unit, repeatable, e.g. udpout:192.168.1.10:14550")
    p.add_argument("--serve-args", default="", metavar="'ARGS'",
                   help="any other serve options, quoted as one argument, e.g. '--seed 3'; "
                        "settings can also go in /etc/minimu-ahrs/config.toml ([serve] table)")
    p.add_argument("--user", default=None,
                   help="run the service as this user (default: the user who ran sudo, else you)")
    p.add_argument("--unit-dir", default=str(UNIT_DIR), help=f"where the unit goes (default {UNIT_DIR})")
    p.add_argument("--no-start", action="store_true", help="install and enable, but do not start now")
    p.add_argument("--dry-run", action="store_true", help="show what would be written and run; change nothing")


def build_spec(args: argparse.Namespace) -> UnitSpec:
    extra: list[str] = []
    if args.imu:
        extra += ["--imu", args.imu]
    for conn in args.mavlink or []:
        extra += ["--mavlink", conn]
    extra += shlex.split(args.serve_args or "")
    user = args.user or default_user()
    try:
        import pwd
        pwd.getpwnam(user)
    except KeyError:
        raise argtypes.UsageError(f"--user {user}: no such user on this machine (create it, or leave "
                                  "--user out to run as the user who ran sudo)") from None
    return UnitSpec(default_exec_argv(extra), user, existing_groups())


def _systemctl(steps: list[list[str]], dry_run: bool) -> None:
    for step in steps:
        print("would run:" if dry_run else "running:", " ".join(step), file=sys.stderr)
        if dry_run:
            continue
        if shutil.which(step[0]) is None:
            raise RuntimeError(f"{step[0]} is not installed: is this a systemd machine? "
                               "Use `minimu-ahrs service print` and set the unit up by hand")
        done = subprocess.run(step, capture_output=True, text=True)
        if done.returncode != 0:
            raise RuntimeError(f"`{' '.join(step)}` failed ({done.returncode}): {done.stderr.strip()}")


def run(args: argparse.Namespace) -> int:
    unit_path = Path(args.unit_dir) / UNIT_NAME
    if args.action == "print":
        sys.stdout.write(build_spec(args).render())
        return 0
    if args.action == "install":
        text = build_spec(args).render()
        if args.dry_run:
            print(f"would write {unit_path}:", file=sys.stderr)
            sys.stdout.write(text)
        else:
            try:
                unit_path.parent.mkdir(parents=True, exist_ok=True)
                tmp = unit_path.with_suffix(".tmp")
                tmp.write_text(text)
                os.replace(tmp, unit_path)
            except PermissionError:
                raise RuntimeError(f"cannot write {unit_path}: permission denied; run it with sudo "
                                   f"(sudo {shlex.quote(sys.argv[0])} service install)") from None
            print(f"wrote {unit_path}", file=sys.stderr)
        steps = [["systemctl", "daemon-reload"],
                 ["systemctl", "enable", UNIT_NAME] if args.no_start else
                 ["systemctl", "enable", "--now", UNIT_NAME]]
        _systemctl(steps, args.dry_run)
        if not args.dry_run:
            print("logs: journalctl -u minimu-ahrs -f; state: " + STATE_DIR, file=sys.stderr)
        return 0
    # uninstall
    _systemctl([["systemctl", "disable", "--now", UNIT_NAME]], args.dry_run)
    if args.dry_run:
        print(f"would remove {unit_path}", file=sys.stderr)
    else:
        try:
            unit_path.unlink(missing_ok=True)
        except PermissionError:
            raise RuntimeError(f"cannot remove {unit_path}: permission denied; run it with sudo") from None
        _systemctl([["systemctl", "daemon-reload"]], False)
        print(f"removed {unit_path} (the state in {STATE_DIR} is kept)", file=sys.stderr)
    return 0
