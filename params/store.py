"""The parameter file: non-default values by name, written atomically, read defensively.

Format: one JSON object `{"format": FORMAT, "version": 1, "params": {NAME: value, ...}}`. JSON so
that a truncated file can never parse as a shorter valid one (a `.parm` text cut mid-number
could); numbers are written as the shortest text that reads back as the same float32.

Writing (crash safety): temporary file in the same directory → write → flush → fsync →
os.replace over the old file → fsync the directory. A crash or power cut at any moment leaves
either the old or the new file, never a mix (rename is atomic on POSIX file systems).

Reading: a missing file is "no saved values". A file that does not parse (corrupt, partial, or
not ours) is renamed aside (`params.json.corrupt-N`) for inspection and reported; the caller
then starts on defaults rather than refusing to start. Imports neither `ahrs` nor `mavlink`.
"""
from __future__ import annotations

import json
import logging
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping

from .atomic_file import remove_stale_temporaries, write_atomically
from .table import f32_repr

log = logging.getLogger(__name__)

FORMAT = "minimu-ahrs.params"
VERSION = 1
FILENAME = "params.json"
APP_DIR = "minimu-ahrs"


def default_state_dir(environ: Mapping[str, str] = os.environ) -> Path:
    """systemd's $STATE_DIRECTORY (first entry), else $XDG_STATE_HOME/minimu-ahrs, else
    ~/.local/state/minimu-ahrs."""
    systemd = environ.get("STATE_DIRECTORY", "")
    if systemd:
        return Path(systemd.split(":")[0])
    xdg = environ.get("XDG_STATE_HOME", "")
    base = Path(xdg) if xdg else Path(environ.get("HOME", str(Path.home()))) / ".local" / "state"
    return base / APP_DIR


class StoreCorrupt(Exception):
    """The file exists but cannot be used; `aside` is where it was moved (None if it could not be)."""

    def __init__(self, message: str, aside: Path | None):
        super().__init__(message)
        self.aside = aside


@dataclass
class Loaded:
    path: Path
    values: dict[str, float] = field(default_factory=dict)   # as stored; the caller validates names
    existed: bool = False


class ParamStore:
    def __init__(self, directory: str | os.PathLike, filename: str = FILENAME):
        self.directory = Path(directory)
        self.path = self.directory / filename

    def __str__(self) -> str:
        return str(self.path)

    # -- reading -------------------------------------------------------------------------------
    def load(self, move_aside: bool = True) -> Loaded:
        """The stored values. Raises StoreCorrupt (after moving the file aside, unless
        `move_aside` is False: a look that must change nothing, `params show`) if unusable."""
        if move_aside:
            remove_stale_temporaries(self.path)
        try:
            data = self.path.read_bytes()
        except FileNotFoundError:
            return Loaded(self.path)
        try:
            values = parse(data)
        except ValueError as err:
            aside = self._move_aside() if move_aside else None
            raise StoreCorrupt(f"{self.path}: {err}", aside) from err
        return Loaded(self.path, values, existed=True)

    def _move_aside(self) -> Path | None:
        for n in range(1, 10000):
            aside = self.path.with_name(f"{self.path.name}.corrupt-{n}")
            if not aside.exists():
                try:
                    os.replace(self.path, aside)
                except OSError as err:
                    log.error("cannot move %s aside: %s", self.path, err)
                    return None
                return aside
        return None

    # -- writing -------------------------------------------------------------------------------
    def save(self, values: Mapping[str, float]) -> None:
        """Atomically replace the file with `values` (name -> number). Raises OSError on failure,
        leaving the old file as it was."""
        self.directory.mkdir(parents=True, exist_ok=True)
        write_atomically(self.path, render(values), 0o644)


def render(values: Mapping[str, float]) -> bytes:
    # The shortest text that reads back as the same float32 (table.f32_repr): 0.95, not 0.9499999881.
    body = {name: json.loads(f32_repr(v)) for name, v in values.items()}
    doc = {"format": FORMAT, "version": VERSION, "params": body}
    return (json.dumps(doc, indent=1, allow_nan=False) + "\n").encode()


def parse(data: bytes) -> dict[str, float]:
    """name -> value from a file's bytes; ValueError saying what is wrong."""
    try:
        doc = json.loads(data.decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as err:
        raise ValueError(f"not a complete parameter file ({err})") from None
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        raise ValueError(f"not a {FORMAT} file")
    if doc.get("version") != VERSION:
        raise ValueError(f"unsupported version {doc.get('version')!r} (this build reads {VERSION})")
    params = doc.get("params")
    if not isinstance(params, dict):
        raise ValueError("no 'params' object")
    out: dict[str, float] = {}
    for name, value in params.items():
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise ValueError(f"{name}: {value!r} is not a number")
        out[str(name)] = float(value)
    return out
