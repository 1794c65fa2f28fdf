"""The service: the composition of board, filter, parameters and links, and its event loop.

One thread, one loop (STYLE §4.8): a selector waits on every link until the next deadline (the
next sensor poll or message due), so samples are read when the sensors have them and a slow peer
never stalls anything. `tick()` does all the work due now, so tests can drive the service with a
FakeClock and no real waiting.
"""
from __future__ import annotations

import logging
import math
import selectors
import threading
from dataclasses import dataclass
from typing import Callable, Hashable

from ahrs import frames, quat
from ahrs.clock import Clock
from params.registry import Registry

from . import telemetry
from .codec import M, Decoder, Encoder, Message
from .links import Link
from .sampler import SENSORS, Sampler
from .streams import Streams

log = logging.getLogger(__name__)

HEARTBEAT_HZ = 1.0
# Stream name -> rate parameter (params/table.py).
RATE_PARAMS = {"ATTITUDE": "SR_ATTITUDE", "ATTITUDE_QUATERNION": "SR_ATT_QUAT",
               "SCALED_IMU": "SR_SCALED_IMU", "RAW_IMU": "SR_RAW_IMU",
               "SYS_STATUS": "SR_SYS_STATUS", "VFR_HUD": "SR_VFR_HUD"}
BOOT_S = 1.0                      # system_status BOOT for this long after start


@dataclass(frozen=True)
class Inbound:
    link: Link
    peer: Hashable
    msg: Message


@dataclass(frozen=True)
class Identity:
    sysid: int = 1
    compid: int = 1
    mav_type: int = M.MAV_TYPE_GENERIC
    autopilot: int = M.MAV_AUTOPILOT_GENERIC


CommandHandler = Callable[[Inbound, list[float | None]], int]


class LinkState:
    """Per link: its decoders (one per peer) and its own stream rates."""

    def __init__(self, link: Link, streams: Streams):
        self.link = link
        self.streams = streams
        self.decoders: dict[Hashable, Decoder] = {}

    def decoder(self, peer: Hashable) -> Decoder:
        d = self.decoders.get(peer)
        if d is None:
            d = self.decoders[peer] = Decoder()
        return d


class Service:
    def __init__(self, sampler: Sampler, clock: Clock, registry: Registry, links: list[Link],
                 identity: Identity | None = None):
        self.sampler, self.clock, self.registry = sampler, clock, registry
        self.identity = identity or Identity(registry.get_int("SYSID_THISMAV"), registry.get_int("MAV_COMPID"))
        self.encoder = Encoder(self.identity.sysid, self.identity.compid)
        self.t_boot_s = clock.now_s()
        self.calibrating = False
        self.handlers: dict[str, Callable[[Inbound], None]] = {"COMMAND_LONG": self._on_command_long,
                                                             "COMMAND_INT": self._on_command_int}
        self.commands: dict[int, CommandHandler] = {}
        self._mount = frames.mounting(registry.get_int("AHRS_ORIENT"))
        self._next_poll_s = self.t_boot_s
        self.links: list[LinkState] = []
        for link in links:
            self.add_link(link)
        registry.subscribe(self._on_param_changed)
        self.sent: dict[str, int] = {}

    # -- links ---------------------------------------------------------------------------------
    def default_rates(self) -> dict[str, float]:
        rates = {name: self.registry.get(p) for name, p in RATE_PARAMS.items()}
        rates["HEARTBEAT"] = HEARTBEAT_HZ
        return rates

    def add_link(self, link: Link) -> LinkState:
        state = LinkState(link, Streams(self.default_rates(), self.clock.now_s()))
        self.links.append(state)
        return state

    def _on_param_changed(self, spec, value: float) -> None:
        if spec.name == "AHRS_ORIENT":
            self._mount = frames.mounting(int(value))
        for stream, pname in RATE_PARAMS.items():
            if pname == spec.name:
                for state in self.links:
                    state.streams.set_rate(stream, value, self.clock.now_s())

    # -- time ----------------------------------------------------------------------------------
    def time_boot_ms(self) -> int:
        return int((self.clock.now_s() - self.t_boot_s) * 1000.0) & 0xFFFFFFFF

    # -- state ---------------------------------------------------------------------------------
    def q_ned_body(self):
        return frames.body_attitude(self.sampler.filter.estimate().q_ned_sensor, self._mount)

    def system_status(self) -> int:
        if self.calibrating:
            return M.MAV_STATE_CALIBRATING
        if self.sampler.latest.healthy != set(SENSORS):
            return M.MAV_STATE_CRITICAL
        if self.clock.now_s() - self.t_boot_s < BOOT_S or not self.sampler.filter.estimate().converged:
            return M.MAV_STATE_BOOT
        return M.MAV_STATE_ACTIVE

    def build(self, name: str) -> Message | None:
        """The message `name` as of now, or None if the unit cannot produce it."""
        latest, t_ms = self.sampler.latest, self.time_boot_ms()
        if name == "HEARTBEAT":
            return telemetry.heartbeat(self.identity.mav_type, self.identity.autopilot, self.system_status())
        if name in ("ATTITUDE", "ATTITUDE_QUATERNION", "VFR_HUD"):
            est = self.sampler.filter.estimate()
            q = frames.body_attitude(est.q_ned_sensor, self._mount)
            rate = telemetry.rotate_to_body(self._mount, est.rate_rad_s)
            if name == "ATTITUDE":
                return telemetry.attitude(t_ms, q, rate)
            if name == "ATTITUDE_QUATERNION":
                return telemetry.attitude_quaternion(t_ms, q, rate)
            return telemetry.vfr_hud(q)
        if name == "SCALED_IMU":
            body = lambda v: telemetry.rotate_to_body(self._mount, v)  # noqa: E731
            temp = latest.gyro.temperature_c if latest.gyro else None
            return telemetry.scaled_imu(t_ms, body(latest.accel_m_s2), body(latest.gyro_rad_s),
                                        body(latest.mag_gauss), temp)
        if name == "RAW_IMU":
            z = (0, 0, 0)
            return telemetry.raw_imu(int((self.clock.now_s() - self.t_boot_s) * 1e6),
                                     latest.accel.raw if latest.accel else z,
                                     latest.gyro.raw if latest.gyro else z,
                                     latest.mag.raw if latest.mag else z,
                                     latest.gyro.temperature_c if latest.gyro else None)
        if name == "SYS_STATUS":
            present = set(SENSORS) | {"ahrs"}
            healthy = set(latest.healthy)
            if self.sampler.filter.estimate().converged:
                healthy.add("ahrs")
            return telemetry.sys_status(present, present, healthy, 0)
        return None

    # -- sending -------------------------------------------------------------------------------
    def send(self, state: LinkState, msg: Message, peer: Hashable | None = None) -> None:
        state.link.send(self.encoder.encode(msg), peer)
        self.sent[msg.get_type()] = self.sent.get(msg.get_type(), 0) + 1

    def reply(self, inbound: Inbound, msg: Message) -> None:
        for state in self.links:
            if state.link is inbound.link:
                self.send(state, msg, inbound.peer)
                return

    def broadcast(self, msg: Message) -> None:
        data = self.encoder.encode(msg)
        for state in self.links:
            state.link.send(data)
        self.sent[msg.get_type()] = self.sent.get(msg.get_type(), 0) + 1

    def _send_due(self, now_s: float) -> None:
        tolerance = self.sampler.period_s / 2
        built: dict[str, bytes | None] = {}
        for state in self.links:
            for name in state.streams.due(now_s, tolerance):
                if name not in built:
                    msg = self.build(name)
                    built[name] = self.encoder.encode(msg) if msg is not None else None
                    if msg is not None:
                        self.sent[name] = self.sent.get(name, 0) + 1
                data = built[name]
                if data is not None:
                    state.link.send(data)

    # -- receiving -----------------------------------------------------------------------------
    def addressed_to_us(self, msg: Message) -> bool:
        ts = getattr(msg, "target_system", 0)
        tc = getattr(msg, "target_component", 0)
        return ts in (0, self.identity.sysid) and tc in (0, self.identity.compid)

    def receive(self, state: LinkState, peer: Hashable, data: bytes) -> None:
        for msg in state.decoder(peer).feed(data):
            inbound = Inbound(state.link, peer, msg)
            handler = self.handlers.get(msg.get_type())
            if handler is None or not self.addressed_to_us(msg):
                continue
            try:
                handler(inbound)
            except Exception:  # bad input never ends the service (MAVProxy #733)
                log.exception("handling %s from %s failed", msg.get_type(), state.link)

    def _ack(self, inbound: Inbound, command: int, result: int, progress: int = 0) -> None:
        msg = inbound.msg
        self.reply(inbound, M.MAVLink_command_ack_message(command, result, progress, 0,
                                                          msg.get_srcSystem(), msg.get_srcComponent()))

    def _dispatch_command(self, inbound: Inbound, command: int, raw_params: list[float]) -> None:
        # NaN in an unused parameter means "not set" (MAVSDK, reference/clients.md §0.7).
        params = [None if (p is None or math.isnan(p)) else float(p) for p in raw_params]
        handler = self.commands.get(command)
        if handler is None:
            self._ack(inbound, command, M.MAV_RESULT_UNSUPPORTED)
            return
        result = handler(inbound, params)
        if result is not None:
            self._ack(inbound, command, result)

    def _on_command_long(self, inbound: Inbound) -> None:
        m = inbound.msg
        self._dispatch_command(inbound, m.command, [m.param1, m.param2, m.param3, m.param4, m.param5,
                                                    m.param6, m.param7])

    def _on_command_int(self, inbound: Inbound) -> None:
        m = inbound.msg
        self._dispatch_command(inbound, m.command, [m.param1, m.param2, m.param3, m.param4, float(m.x),
                                                    float(m.y), m.z])

    # -- the loop ------------------------------------------------------------------------------
    def tick(self) -> float:
        """Do everything due now; return the time (clock seconds) of the next deadline."""
        now = self.clock.now_s()
        if now >= self._next_poll_s:
            self.sampler.poll()
            self._next_poll_s += self.sampler.period_s
            if self._next_poll_s < now:                  # fell behind (e.g. a stall): resync
                self._next_poll_s = now + self.sampler.period_s
        self._send_due(now)
        nxt = min([self._next_poll_s] + [s.streams.next_due_s() for s in self.links])
        return nxt

    def poll_links(self, timeout_s: float, selector: selectors.BaseSelector) -> None:
        for key, _ in selector.select(timeout_s):
            state: LinkState = key.data
            for peer, data in state.link.receive():
                self.receive(state, peer, data)

    def run(self, stop: threading.Event | None = None) -> None:
        """Serve until `stop` is set (or KeyboardInterrupt)."""
        stop = stop or threading.Event()
        selector = selectors.DefaultSelector()
        registered: dict[int, LinkState] = {}
        try:
            while not stop.is_set():
                wanted = {fd: s for s in self.links for fd in [s.link.fileno(), *s.link.extra_filenos()]}
                for fd in set(registered) - set(wanted):
                    selector.unregister(fd)
                    del registered[fd]
                for fd, s in wanted.items():
                    if fd not in registered:
                        selector.register(fd, selectors.EVENT_READ, s)
                        registered[fd] = s
                deadline = self.tick()
                self.poll_links(max(0.0, min(deadline - self.clock.now_s(), 0.1)), selector)
        finally:
            selector.close()

    def close(self) -> None:
        for state in self.links:
            state.link.close()
