"""An independent MAVLink 2 signer/verifier for tests, written from the devguide
(guide/message_signing.md, guide/serialization.md), so signing tests do not trust pymavlink (or
mavlink/protocol/signing.py) on both ends. pymavlink is used only to lay out a message's payload bytes and
for the dialect's CRC_EXTRA table; header, CRC, signed flag and signature are computed here.
"""
from __future__ import annotations

import hashlib
import struct

from pymavlink.dialects.v20 import ardupilotmega as dialect

EPOCH_UNIX_S = 1_420_070_400


def x25(data: bytes, crc: int = 0xFFFF) -> int:
    """CRC-16/MCRF4XX (MAVLink's X.25 checksum), bit by bit from the definition."""
    for b in data:
        tmp = b ^ (crc & 0xFF)
        tmp = (tmp ^ (tmp << 4)) & 0xFF
        crc = ((crc >> 8) ^ (tmp << 8) ^ (tmp << 3) ^ (tmp >> 4)) & 0xFFFF
    return crc


def payload_of(msg) -> bytes:
    """The message's payload bytes (trailing zeros trimmed, as MAVLink 2 sends them)."""
    mav = dialect.MAVLink(None)
    frame = msg.pack(mav)
    return bytes(frame[10:10 + frame[1]])


def ticks(unix_s: float) -> int:
    return int((unix_s - EPOCH_UNIX_S) * 100_000)


def signed_frame(msg, key: bytes, timestamp: int, link_id: int = 0, sysid: int = 255, compid: int = 190,
                 seq: int = 0) -> bytes:
    """A complete signed MAVLink 2 frame for `msg`."""
    payload = payload_of(msg)
    msgid = msg.get_msgId()
    header = bytes([0xFD, len(payload), 0x01, 0x00, seq & 0xFF, sysid, compid]) + struct.pack("<I", msgid)[:3]
    crc = x25(header[1:] + payload + bytes([msg.crc_extra]))
    body = header + payload + struct.pack("<H", crc)
    block = bytes([link_id]) + struct.pack("<Q", timestamp)[:6]
    signature = hashlib.sha256(key + body + block).digest()[:6]
    return body + block + signature


def unsigned_frame(msg, sysid: int = 255, compid: int = 190, seq: int = 0) -> bytes:
    payload = payload_of(msg)
    header = bytes([0xFD, len(payload), 0x00, 0x00, seq & 0xFF, sysid, compid]) + struct.pack("<I", msg.get_msgId())[:3]
    crc = x25(header[1:] + payload + bytes([msg.crc_extra]))
    return header + payload + struct.pack("<H", crc)


def split_frames(data: bytes) -> list[bytes]:
    """MAVLink 2 frames in `data` (as one UDP datagram or a byte stream holds them)."""
    out, i = [], 0
    while i < len(data):
        if data[i] != 0xFD or i + 10 > len(data):
            i += 1
            continue
        n = 10 + data[i + 1] + 2 + (13 if data[i + 2] & 1 else 0)
        out.append(data[i:i + n])
        i += n
    return out


def verify(frame: bytes, key: bytes) -> tuple[bool, int, int]:
    """(signature valid, link_id, timestamp) of a signed frame; (False, -1, -1) if unsigned.
    Also checks the CRC from the dialect's CRC_EXTRA."""
    if frame[0] != 0xFD or not frame[2] & 0x01:
        return False, -1, -1
    n = frame[1]
    msgid = int.from_bytes(frame[7:10], "little")
    crc_extra = dialect.mavlink_map[msgid].crc_extra
    crc = x25(frame[1:10 + n] + bytes([crc_extra]))
    if struct.unpack("<H", frame[10 + n:12 + n])[0] != crc:
        return False, -1, -1
    link_id = frame[-13]
    ts = int.from_bytes(frame[-12:-6], "little")
    ok = hashlib.sha256(key + frame[:-6]).digest()[:6] == frame[-6:]
    return ok, link_id, ts
