"""`minimu-ahrs signing`: the MAVLink 2 signing key in the state directory (mavlink/protocol/signing.py).

    minimu-ahrs signing keygen                   # a random 32-byte key; prints its fingerprint
    minimu-ahrs signing keygen --passphrase      # key = SHA-256(passphrase), read from stdin or
                                                 # prompted: the same key MAVProxy's `signing setup
                                                 # PASSPHRASE` and Mission Planner derive
    minimu-ahrs signing show-fingerprint
    minimu-ahrs signing remove                   # signing off

The key file is written owner-only (0600) and the key is never printed or logged; only its
fingerprint is. A running unit reads the file when it starts (restart it after a change), or takes
a key from a ground station's SETUP_SIGNING on a link marked secure. Exit status 0 ok, 1 failure
(the key file is unusable, or exists and --force was not given), 2 bad usage.
"""
from __future__ import annotations

import argparse
import getpass
import sys

from mavlink.protocol import signing as sg

NAME = "signing"
HELP = "MAVLink 2 signing key: keygen, show-fingerprint, remove"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("action", choices=("keygen", "show-fingerprint", "remove"))
    p.add_argument("--state-dir", metavar="DIR", default=None,
                   help="the unit's state directory (default as `serve`: $STATE_DIRECTORY under systemd, "
                        "else ~/.local/state/minimu-ahrs)")
    p.add_argument("--passphrase", action="store_true",
                   help="keygen: derive the key from a passphrase read from stdin (or prompted on a terminal)")
    p.add_argument("--force", action="store_true", help="keygen: replace an existing key")


def _store(args) -> sg.KeyStore:
    from params.store import default_state_dir
    return sg.KeyStore(args.state_dir or default_state_dir())


def _read_passphrase() -> str:
    if sys.stdin.isatty():
        first = getpass.getpass("passphrase: ")
        if getpass.getpass("again: ") != first:
            raise ValueError("the passphrases differ")
        return first
    return sys.stdin.readline().rstrip("\r\n")


def run(args: argparse.Namespace) -> int:
    store = _store(args)
    if args.action == "show-fingerprint":
        try:
            record = store.load()
        except sg.KeyFileError as err:
            print(f"signing: {err}", file=sys.stderr)
            return 1
        print(f"{sg.fingerprint(record.key)} {store.path}" if record else f"no key at {store.path}")
        return 0
    if args.action == "remove":
        print(f"removed {store.path}" if store.remove() else f"no key at {store.path}")
        return 0
    if store.path.exists() and not args.force:
        print(f"signing: {store.path} exists; --force replaces it", file=sys.stderr)
        return 1
    if args.passphrase:
        phrase = _read_passphrase()
        if len(phrase) < 8:
            print("signing: a passphrase of at least 8 characters, please", file=sys.stderr)
            return 2
        key = sg.key_from_passphrase(phrase)
    else:
        key = sg.generate_key()
    store.save(sg.KeyRecord(key, sg.unix_to_ticks(__import__("time").time())))
    print(f"{sg.fingerprint(key)} {store.path}")
    return 0
