"""The MAVLink 2 codec: pymavlink's generated ardupilotmega dialect used as a pure encoder/decoder.

We never import `pymavlink.mavutil` here (it writes os.environ and picks the wire version from it,
STYLE §3); MAVLink 2 is forced by packing with the v20 dialect module.
"""
from __future__ import annotations

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

M = mavlink2
Message = mavlink2.MAVLink_message


class Encoder:
    """Packs messages with our system/component id and one sequence counter for all links."""

    def __init__(self, sysid: int, compid: int):
        self.mav = mavlink2.MAVLink(None, srcSystem=sysid, srcComponent=compid)

    @property
    def sysid(self) -> int:
        return self.mav.srcSystem

    @property
    def compid(self) -> int:
        return self.mav.srcComponent

    def encode(self, msg: Message) -> bytes:
        return msg.pack(self.mav)


class Decoder:
    """One per peer stream: turns bytes into messages, dropping garbage and bad CRCs."""

    def __init__(self):
        self.mav = mavlink2.MAVLink(None)
        self.mav.robust_parsing = True
        self.bad_frames = 0

    def feed(self, data: bytes) -> list[Message]:
        try:
            msgs = self.mav.parse_buffer(data) or []
        except Exception:  # pymavlink raises on some malformed frames even when robust
            self.bad_frames += 1
            self.mav.buf = bytearray()
            self.mav.buf_index = 0
            return []
        good = []
        for msg in msgs:
            if msg.get_type() == "BAD_DATA":
                self.bad_frames += 1
            else:
                good.append(msg)
        return good
