"""The MAVLink 2 codec: pymavlink's generated ardupilotmega dialect used as a pure encoder/decoder.

We never import `pymavlink.mavutil` here (it writes os.environ and picks the wire version from it,
STYLE §3); MAVLink 2 is forced by packing with the v20 dialect module.
"""
from __future__ import annotations

import struct

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

M = mavlink2
Message = mavlink2.MAVLink_message


class Encoder:
    """Packs messages with our system/component id and one sequence counter for all links.

    `signer` (mavlink/protocol/signing.py `Signing`, installed by signing.install) signs every frame
    while a key is in force: `signer.stamp(mav)` sets pymavlink's key and timestamp per pack."""

    def __init__(self, sysid: int, compid: int):
        self.mav = mavlink2.MAVLink(None, srcSystem=sysid, srcComponent=compid)
        self.signer = None

    @property
    def sysid(self) -> int:
        return self.mav.srcSystem

    @property
    def compid(self) -> int:
        return self.mav.srcComponent

    def encode(self, msg: Message) -> bytes:
        if self.signer is not None:
            self.signer.stamp(self.mav)
        return msg.pack(self.mav)


class Decoder:
    """One per peer stream: turns bytes into messages, dropping garbage and bad CRCs.

    It holds no signing key, so pymavlink parses signed frames without judging them; the
    service's `admit` hook (mavlink/protocol/signing.py) judges each frame (reference §7.2 caveat).

    `push(data)` only queues bytes; `take(n)` decodes at most `n` items (a message or a piece of
    garbage each), so the service can bound its work per tick (issue 17); `feed` does both."""

    def __init__(self):
        self.mav = mavlink2.MAVLink(None)
        self.mav.robust_parsing = True
        self.bad_frames = 0
        self.unknown = 0

    def push(self, data: bytes) -> None:
        self.mav.buf.extend(data)

    def pending_bytes(self) -> int:
        return len(self.mav.buf) - self.mav.buf_index

    def take(self, max_items: int) -> tuple[list[Message], int]:
        """Up to `max_items` items decoded from the queued bytes: (good messages, items used).
        Fewer when the rest is an incomplete frame (it waits for more bytes)."""
        good: list[Message] = []
        items = 0
        mav = self.mav
        while items < max_items and len(mav.buf) > mav.buf_index:
            try:
                msg = mav.parse_char(b"")
            except Exception:  # pymavlink raises on some malformed frames even when robust
                self.bad_frames += 1
                items += 1
                self.reset()
                break
            if msg is None:
                break
            items += 1
            if msg.get_type() == "BAD_DATA":
                self.bad_frames += 1
            elif isinstance(msg, mavlink2.MAVLink_unknown):
                self.unknown += 1             # an id we have no CRC_EXTRA for: unverifiable, dropped
            else:
                good.append(msg)
        return good, items

    def reset(self) -> None:
        """Forget queued bytes (a half-read frame)."""
        self.mav.buf = bytearray()
        self.mav.buf_index = 0
        self.mav.expected_length = mavlink2.HEADER_LEN_V1 + 2

    def feed(self, data: bytes) -> list[Message]:
        """Queue `data` and decode everything complete (no bound: tools and tests)."""
        self.push(data)
        return self.take(1 << 62)[0]


class ProtocolVersionMessage(Message):
    """PROTOCOL_VERSION (300), which pymavlink's generated dialects (2.4.x) leave out [XC].

    Wire order: version, min_version, max_version (uint16), spec_version_hash, library_version_hash
    (uint8[8]). CRC_EXTRA 217 is the MAVLink rule (x25 of "PROTOCOL_VERSION " and each field's
    "type name " plus array length) applied to that definition; tests check it by that rule.
    Receivers with an older dialect see it as an unknown message id, which they drop.
    """

    id = 300
    msgname = "PROTOCOL_VERSION"
    fieldnames = ["version", "min_version", "max_version", "spec_version_hash", "library_version_hash"]
    crc_extra = 217
    unpacker = struct.Struct("<HHH8s8s")

    def __init__(self, version: int, min_version: int, max_version: int,
                 spec_version_hash: bytes = bytes(8), library_version_hash: bytes = bytes(8)):
        Message.__init__(self, self.id, self.msgname)
        self._fieldnames = self.fieldnames
        self.version, self.min_version, self.max_version = version, min_version, max_version
        self.spec_version_hash, self.library_version_hash = spec_version_hash, library_version_hash

    def pack(self, mav, force_mavlink1: bool = False) -> bytes:
        payload = self.unpacker.pack(self.version, self.min_version, self.max_version,
                                     self.spec_version_hash, self.library_version_hash)
        return self._pack(mav, self.crc_extra, payload, force_mavlink1=force_mavlink1)
