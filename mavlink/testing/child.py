"""The child side of process.py: a ThreadUnit driven by JSON lines on stdin (protocol there).

Run by ProcessUnit as `python -m mavlink.testing.child`; it stops when told or when its stdin
closes (the parent is gone), so it never outlives the test that started it.
"""
from __future__ import annotations

import json
import logging
import sys


def _send(obj: dict) -> None:
    sys.stdout.write(json.dumps(obj) + "\n")
    sys.stdout.flush()


def main() -> int:
    logging.basicConfig(level=logging.WARNING, stream=sys.stderr,
                        format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    from mavlink.testing.unit import ThreadUnit, UnitConfig
    from mavlink.testing.controls import OPS

    try:
        unit = ThreadUnit(UnitConfig(**json.loads(sys.stdin.readline())))
        unit.start()
    except Exception as err:  # noqa: BLE001 - said to the parent, then exit 1
        _send({"error": f"{type(err).__name__}: {err}"})
        return 1
    try:
        _send({"ready": {"port": unit.port, "sysid": unit.sysid, "compid": unit.compid}})
        for line in sys.stdin:
            req = json.loads(line)
            if req.get("op") == "stop":
                break
            try:
                if req.get("op") not in OPS:
                    raise ValueError(f"unknown operation {req.get('op')!r}")
                value = unit._call(req["op"], **req.get("args", {}))
            except Exception as err:  # noqa: BLE001 - goes back to the caller
                _send({"id": req.get("id"), "ok": False, "error": f"{type(err).__name__}: {err}"})
            else:
                _send({"id": req.get("id"), "ok": True, "value": value})
    finally:
        unit.stop()
    try:
        _send({"stopped": True})
    except OSError:                  # the parent is gone already
        pass
    return 0


if __name__ == "__main__":
    sys.exit(main())
