"""A raw UDP peer for robustness tests: sends bytes we built ourselves, reads whole datagrams.
No pymavlink connection logic, so hostile and hand-signed frames go out exactly as written."""
from __future__ import annotations

import socket

from pymavlink.dialects.v20 import ardupilotmega as dialect

from tests.support.recv import until
from tests.support.signer import split_frames


class RawPeer:
    def __init__(self, port: int, host: str = "127.0.0.1"):
        self.addr = (host, port)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.parser = dialect.MAVLink(None)
        self.parser.robust_parsing = True
        self.seq = 0

    def send(self, data: bytes) -> None:
        self.sock.sendto(data, self.addr)

    def frames(self, timeout_s: float) -> list[tuple[bytes, object]]:
        """Every (frame bytes, decoded message) that arrives within `timeout_s` of the first read."""
        self.sock.settimeout(timeout_s)
        try:
            data, _ = self.sock.recvfrom(65535)
        except socket.timeout:
            return []
        out = []
        for f in split_frames(data):
            msgs = self.parser.parse_buffer(f) or []
            out.extend((f, m) for m in msgs)
        return out

    def wait_for(self, predicate, timeout_s: float = 30.0, seen: list | None = None):
        """The first (frame, msg) with predicate(msg) true; AssertionError after `timeout_s`."""
        def poll(left):
            for f, m in self.frames(min(left, 1.0)):
                if seen is not None:
                    seen.append((f, m))
                if m.get_type() != "BAD_DATA" and predicate(m):
                    return f, m
            return None
        return until(poll, timeout_s, "the expected message")

    def close(self) -> None:
        self.sock.close()
