"""MAVLink telemetry logs (`.tlog`): record a running unit, and read a log back as replay input.

The format is MAVProxy's: each frame is preceded by its arrival time, 8 bytes big-endian, in µs
since the UNIX epoch. pymavlink (`mavlogdump.py`, MAVExplorer) reads it as it is.

Signatures are stripped (`strip_signature`): the MAVLink signing guidance is that a log should not
keep them (a log holds no key, so they prove nothing to its reader, and a log handed around must not
be a source of frames to replay). The signed flag is cleared and the CRC, which covers it,
recomputed, so the logged frame is the same message, unsigned.

What a recording holds (one file, in the order things happened):
- PARAM_VALUE for every parameter, at the start: the settings the estimate was made with;
- one NAMED_VALUE_FLOAT `GYR_DELAY` after them: the gyro chip's filter delay in s, which the
  unit's filter makes up when AHRS_QF_LEAD is 1 (`recorded_gyro_delay_s`);
- one HIGHRES_IMU per sensor sample read (sample-per-message): `time_usec` is the sample's own
  time since boot, `fields_updated` says which sensor it is (accel 0x007, gyro 0x038, mag 0x1C0,
  temperature 0x1000), values in SI as the drivers give them, uncalibrated, in the sensor frame;
  invalid magnetometer samples (overflow), which the filter never sees, are left out;
- everything a ground station on a link sees at the default rates (HEARTBEAT, ATTITUDE,
  SCALED_IMU, SYS_STATUS, STATUSTEXT ...), plus ATTITUDE_QUATERNION: the outputs.

The sampler fuses a poll's accelerometer and magnetometer samples with the newest gyro sample of
that poll (see `mavlink.unit.sampler`); `replay_rows` groups the samples back the same way, so a log
replayed through the same filter reproduces the same estimate (to float32 and µs rounding).

No pymavlink.mavutil here (it writes os.environ): frames are split by their own headers and
decoded with the codec's dialect.
"""
from __future__ import annotations

from dataclasses import dataclass
import logging
import math
import os
import struct
import time
from typing import BinaryIO, Callable, Hashable, Iterable, Iterator

from ahrs.types import AccelSample, GyroSample, MagSample, Vec3
from mavlink.protocol.codec import M, Message
from mavlink.protocol.links import Link, LinkSpec

log = logging.getLogger(__name__)

STAMP = struct.Struct(">Q")
ACCEL_BITS, GYRO_BITS, MAG_BITS, TEMP_BITS = 0x007, 0x038, 0x1C0, 0x1000
GYRO_DELAY_NAME = "GYR_DELAY"    # NAMED_VALUE_FLOAT name (at most 10 characters)
RECORD_QUAT_HZ = 25.0            # ATTITUDE_QUATERNION in the log when the link default is off
FLUSH_PERIOD_S = 1.0             # at most this much of a log is lost if the unit loses power


class TlogError(ValueError):
    """A file is not a readable tlog; the message names the file and the byte offset."""


# -- writing ---------------------------------------------------------------------------------------
def strip_signature(frame: bytes) -> bytes:
    """A signed MAVLink 2 frame without its 13-byte signature block (flag cleared, CRC redone);
    any other frame unchanged."""
    if len(frame) < 12 or frame[0] != 0xFD or not frame[2] & 0x01 or len(frame) != 10 + frame[1] + 2 + 13:
        return frame
    msgid = frame[7] | frame[8] << 8 | frame[9] << 16
    cls = M.mavlink_map.get(msgid)
    crc_extra = cls.crc_extra if cls is not None else EXTRA_CRCS.get(msgid)
    if crc_extra is None:
        return frame                     # an id we cannot re-check: leave it as sent
    body = bytearray(frame[:10 + frame[1]])
    body[2] &= ~0x01
    crc = M.x25crc(bytes(body[1:]))
    crc.accumulate(bytes([crc_extra]))
    return bytes(body) + struct.pack("<H", crc.crc)


EXTRA_CRCS = {300: 217}                  # PROTOCOL_VERSION (codec.ProtocolVersionMessage)


class TlogWriter:
    """Appends timestamped frames to a binary file; flushes about once a second."""

    def __init__(self, f: BinaryIO, wall_clock_s: Callable[[], float] = time.time):
        self.f, self.wall_clock_s = f, wall_clock_s
        self._last_flush_s = wall_clock_s()
        self.frames = 0
        self.bytes = 0

    def write(self, frame: bytes) -> None:
        frame = strip_signature(frame)
        now = self.wall_clock_s()
        self.f.write(STAMP.pack(int(now * 1e6)) + frame)
        self.frames += 1
        self.bytes += STAMP.size + len(frame)
        if now - self._last_flush_s >= FLUSH_PERIOD_S:
            self.f.flush()
            self._last_flush_s = now

    def close(self) -> None:
        if not self.f.closed:
            self.f.flush()
            self.f.close()


def sample_message(sample: GyroSample | AccelSample | MagSample, time_usec: int) -> Message:
    """One sensor sample as HIGHRES_IMU (only its own fields marked updated)."""
    z3: Vec3 = (0.0, 0.0, 0.0)
    acc, gyro, mag, temp, bits = z3, z3, z3, 0.0, 0
    if isinstance(sample, GyroSample):
        gyro, bits = sample.rate_rad_s, GYRO_BITS
        if sample.temperature_c is not None:
            temp, bits = sample.temperature_c, bits | TEMP_BITS
    elif isinstance(sample, AccelSample):
        acc, bits = sample.accel_m_s2, ACCEL_BITS
    elif isinstance(sample, MagSample):
        mag, bits = sample.field_gauss, MAG_BITS
    else:
        raise TypeError(f"not a sensor sample: {sample!r}")
    return M.MAVLink_highres_imu_message(time_usec, *acc, *gyro, *mag, 0.0, 0.0, 0.0, temp, bits, 0)


class RecordLink(Link):
    """A link whose only peer is the log: the service streams to it as to a ground station.

    It never receives; `fileno()` is the read end of a pipe nobody writes, so the service's
    selector can hold it like any other link.
    """

    def __init__(self, writer: TlogWriter, path: str):
        self.writer, self.path = writer, path
        self.spec = LinkSpec("record", device=path)
        self._r, self._w = os.pipe()

    def fileno(self) -> int:
        return self._r

    def receive(self, limit: int = 0, room=None) -> list[tuple[Hashable, bytes]]:
        return []

    def send(self, data: bytes, peer: Hashable | None = None) -> None:
        self.writer.write(data)

    def close(self) -> None:
        for fd in (self._r, self._w):
            try:
                os.close(fd)
            except OSError:
                pass
        self._r = self._w = -1
        self.writer.close()

    def __str__(self) -> str:
        return f"record:{self.path}"


class Recorder:
    """Records a service into a tlog: raw samples from the sampler's listeners, outputs as a link."""

    def __init__(self, service, path: str, wall_clock_s: Callable[[], float] = time.time):
        self.service, self.path = service, path
        self.writer = TlogWriter(open(path, "wb"), wall_clock_s)
        self.link = RecordLink(self.writer, path)
        self.skipped_invalid = 0
        self._write_params()
        state = service.add_link(self.link)
        if not (state.streams.interval_s("ATTITUDE_QUATERNION") or 0) > 0:
            state.streams.set_rate("ATTITUDE_QUATERNION", RECORD_QUAT_HZ, service.clock.now_s())
        service.sampler.listeners.append(self.on_sample)

    def _write_params(self) -> None:
        items = self.service.registry.items()
        for i, (spec, value) in enumerate(items):
            msg = M.MAVLink_param_value_message(spec.name.encode(), float(value),
                                                M.MAV_PARAM_TYPE_REAL32, len(items), i)
            self.writer.write(self.service.encoder.encode(msg))
        delay = M.MAVLink_named_value_float_message(0, GYRO_DELAY_NAME.encode(),
                                                    float(self.service.sampler.gyro_delay_s))
        self.writer.write(self.service.encoder.encode(delay))

    def on_sample(self, sample) -> None:
        if isinstance(sample, MagSample) and not sample.valid:
            self.skipped_invalid += 1
            return
        t_us = int(round((sample.t_s - self.service.t_boot_s) * 1e6))
        self.writer.write(self.service.encoder.encode(sample_message(sample, max(t_us, 0))))


# -- reading ---------------------------------------------------------------------------------------
def _frame_length(buf: bytes, i: int) -> int | None:
    """Length of the MAVLink frame starting at buf[i], or None if buf[i] is not a frame start."""
    magic = buf[i]
    if magic == 0xFD and i + 3 <= len(buf):
        payload, incompat = buf[i + 1], buf[i + 2]
        return 10 + payload + 2 + (13 if incompat & 0x01 else 0)
    if magic == 0xFE and i + 2 <= len(buf):
        return 6 + buf[i + 1] + 2
    return None


def iter_frames(data: bytes, source: str = "<tlog>") -> Iterator[tuple[float, bytes]]:
    """(UNIX time in s, frame bytes) for every record; raises TlogError on a broken layout."""
    i, n = 0, len(data)
    while i < n:
        if i + STAMP.size + 1 > n:
            log.warning("%s: %d stray bytes at the end ignored (a log cut short?)", source, n - i)
            return
        (t_us,) = STAMP.unpack_from(data, i)
        length = _frame_length(data, i + STAMP.size)
        if length is None:
            raise TlogError(f"{source}: no MAVLink frame at byte {i + STAMP.size} (0x{data[i + STAMP.size]:02x}); "
                            "is this a .tlog (MAVProxy/minimu-ahrs telemetry log)?")
        end = i + STAMP.size + length
        if end > n:
            log.warning("%s: last frame cut short at byte %d; ignored", source, i)
            return
        yield t_us * 1e-6, data[i + STAMP.size:end]
        i = end


def iter_messages(data: bytes, source: str = "<tlog>",
                  progress: Callable[[int, int], None] | None = None) -> Iterator[tuple[float, Message]]:
    """(UNIX time in s, message) for every frame that decodes; bad CRCs are counted and skipped."""
    mav = M.MAVLink(None)
    mav.robust_parsing = True
    bad = 0
    done = 0
    for t_s, frame in iter_frames(data, source):
        done += STAMP.size + len(frame)
        try:
            msgs = mav.parse_buffer(frame) or []
        except Exception:
            msgs, mav.buf, mav.buf_index = [], bytearray(), 0
            bad += 1
        for msg in msgs:
            if msg.get_type() == "BAD_DATA":
                bad += 1
            else:
                yield t_s, msg
        if progress is not None:
            progress(done, len(data))
    if bad:
        log.warning("%s: %d frames did not decode and were skipped", source, bad)


@dataclass
class _Row:
    t_s: float
    gyro: Vec3 | None = None
    accel: Vec3 | None = None
    mag: Vec3 | None = None


def replay_rows(messages: Iterable[Message]) -> Iterator[tuple[float, Vec3 | None, Vec3 | None, Vec3 | None]]:
    """(t_s since boot, gyro rad/s, accel m/s², mag gauss) per filter update, from HIGHRES_IMU samples.

    The grouping the sampler uses: an accelerometer or magnetometer sample goes with the gyro
    sample before it unless that update already has one of its kind; alone it starts its own
    update at its own time.
    """
    row: _Row | None = None
    for msg in messages:
        if msg.get_type() != "HIGHRES_IMU":
            continue
        bits, t_s = msg.fields_updated, msg.time_usec * 1e-6
        if bits & GYRO_BITS == GYRO_BITS:
            if row is not None:
                yield row.t_s, row.gyro, row.accel, row.mag
            row = _Row(t_s, gyro=(msg.xgyro, msg.ygyro, msg.zgyro))
        for mask, name, value in ((ACCEL_BITS, "accel", (msg.xacc, msg.yacc, msg.zacc)),
                                  (MAG_BITS, "mag", (msg.xmag, msg.ymag, msg.zmag))):
            if bits & mask != mask:
                continue
            if row is None or getattr(row, name) is not None:
                if row is not None:
                    yield row.t_s, row.gyro, row.accel, row.mag
                row = _Row(t_s)
            setattr(row, name, value)
    if row is not None:
        yield row.t_s, row.gyro, row.accel, row.mag


def _cells(v: Vec3 | None) -> str:
    return ",," if v is None else f"{v[0]!r},{v[1]!r},{v[2]!r}"


def csv_lines(data: bytes, source: str = "<tlog>",
              progress: Callable[[int, int], None] | None = None) -> Iterator[str]:
    """The log as replay CSV text (`ahrs.replay` input), one line per filter update.

    Times are since the unit's boot, in s; an update whose time does not increase (two samples
    in the same µs, which the sampler does not produce) is dropped and counted in the log.
    """
    yield "t,gx,gy,gz,ax,ay,az,mx,my,mz\n"
    last_t, dropped = -math.inf, 0
    for t_s, gyro, accel, mag in replay_rows(m for _, m in iter_messages(data, source, progress)):
        if t_s <= last_t:
            dropped += 1
            continue
        last_t = t_s
        yield f"{t_s!r},{_cells(gyro)},{_cells(accel)},{_cells(mag)}\n"
    if dropped:
        log.warning("%s: %d updates did not advance in time and were dropped", source, dropped)


def recorded_params(data: bytes, source: str = "<tlog>") -> dict[str, float]:
    """The parameter values a log recorded (the PARAM_VALUEs written at its start), by name."""
    values: dict[str, float] = {}
    for _, msg in iter_messages(data, source):
        if msg.get_type() == "PARAM_VALUE":
            name = msg.param_id if isinstance(msg.param_id, str) else msg.param_id.decode("ascii", "replace")
            values[name.rstrip("\x00")] = float(msg.param_value)
        elif msg.get_type() == "HIGHRES_IMU" and values:
            break                                   # the parameters come before the first sample
    return values


def recorded_gyro_delay_s(data: bytes, source: str = "<tlog>") -> float:
    """The gyro delay a log recorded after its parameters (0 for a log from before it was recorded)."""
    for _, msg in iter_messages(data, source):
        if msg.get_type() == "NAMED_VALUE_FLOAT":
            name = msg.name if isinstance(msg.name, str) else msg.name.decode("ascii", "replace")
            if name.rstrip("\x00") == GYRO_DELAY_NAME and math.isfinite(msg.value) and msg.value >= 0.0:
                return float(msg.value)
        elif msg.get_type() == "HIGHRES_IMU":
            break                                   # it comes before the first sample
    return 0.0


def is_tlog(path: str) -> bool:
    """True for a .tlog name, or a file that starts with a timestamp and a MAVLink frame."""
    if path.endswith(".tlog"):
        return True
    try:
        with open(path, "rb") as f:
            head = f.read(9)
    except OSError:
        return False
    # A µs UNIX time is below 2**56, so a tlog's first byte is 0; a CSV starts with text.
    return len(head) == 9 and head[0] == 0 and head[8] in (0xFD, 0xFE)
