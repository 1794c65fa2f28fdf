"""List downloads are paced by each link's byte budget (reference mavlink.md §5.3, §2.8), driven by
a FakeClock through the protocol's periodic hook: no sockets, no waiting."""
from __future__ import annotations

from ahrs.clock import FakeClock
from mavlink.protocol import param_protocol
from mavlink.protocol.codec import Decoder, Encoder
from mavlink.unit.service import Inbound
from params.registry import Registry


class FakeLink:
    def __init__(self, bytes_per_s=None):
        self.bytes_per_s = bytes_per_s
        self.sent: list[tuple[float, bytes]] = []
        self.clock = None

    def send(self, data, peer=None):
        self.sent.append((self.clock.now_s(), data))


class FakeState:
    def __init__(self, link):
        self.link = link


class FakeService:
    """Just the API param_protocol uses (service.py's names)."""

    def __init__(self, clock, links):
        self.clock, self.registry = clock, Registry()
        self.handlers, self.commands, self.periodic, self.texts = {}, {}, [], []
        self.links = [FakeState(link) for link in links]
        for link in links:
            link.clock = clock
        self.encoder = Encoder(1, 1)

    def register_command(self, command, handler, cancel=None):
        self.commands[command] = handler

    def add_periodic(self, fn):
        self.periodic.append(fn)

    def send_statustext(self, text, severity=6):
        self.texts.append(text)

    def state_of(self, link):
        return next(s for s in self.links if s.link is link)

    def send(self, state, msg, peer=None):
        state.link.send(self.encoder.encode(msg), peer)

    def reply(self, inbound, msg):
        self.send(self.state_of(inbound.link), msg, inbound.peer)

    def broadcast(self, msg):
        for s in self.links:
            s.link.send(self.encoder.encode(msg))

    def run_until(self, t_end):
        """Call the periodic hook at every deadline it asks for (as Service.tick does)."""
        while self.clock.now_s() < t_end:
            nxt = min([t for t in (fn(self.clock.now_s()) for fn in self.periodic) if t is not None],
                      default=t_end)
            self.clock.set(min(max(nxt, self.clock.now_s() + 1e-4), t_end))


def request_list(service, link):
    msg = param_protocol.M.MAVLink_param_request_list_message(1, 1)
    service.handlers["PARAM_REQUEST_LIST"](Inbound(link, "peer", msg))


def indexes(link):
    out = []
    for _, data in link.sent:
        out += [m.param_index for m in Decoder().feed(data) if m.get_type() == "PARAM_VALUE"]
    return out


def test_serial_download_keeps_to_30_percent_of_57600_baud():
    clock = FakeClock(100.0)
    link = FakeLink(bytes_per_s=5760.0)
    service = FakeService(clock, [link])
    param_protocol.install(service)
    request_list(service, link)
    service.run_until(110.0)
    n = len(service.registry)
    assert sorted(indexes(link)) == list(range(n))
    t = [ts for ts, _ in link.sent]
    duration = t[-1] - t[0]
    sent_bytes = sum(len(d) for _, d in link.sent)
    assert sent_bytes / max(duration, 1e-9) <= 0.3 * 5760 * 1.1           # within the budget
    expected = n * param_protocol.PARAM_VALUE_BYTES / (0.3 * 5760)
    assert duration < expected + 0.1                                        # and not slower
    rate = 0.3 * 5760
    burst = max(2 * 37, rate * param_protocol.BURST_S)
    for a in t:                                                             # never a long burst
        window = [x for x in t if a <= x < a + 0.1]
        assert len(window) * 37 <= burst + rate * 0.1 + 37


def test_udp_download_is_a_few_ticks_and_a_restart_sends_all_again():
    clock = FakeClock(0.0)
    link = FakeLink(None)
    service = FakeService(clock, [link])
    param_protocol.install(service)
    request_list(service, link)
    assert service.periodic[0](clock.now_s()) == clock.now_s()             # more due at once
    request_list(service, link)                                             # restart mid-download
    service.run_until(1.0)
    got = indexes(link)
    n = len(service.registry)
    assert set(got) == set(range(n)) and len(got) == n + param_protocol.UNPACED_PER_TICK
    assert max(ts for ts, _ in link.sent) < 0.01                            # within a few ticks
    assert service.periodic[0](clock.now_s()) is None                       # idle afterwards


def test_two_links_each_get_their_own_download():
    clock = FakeClock(0.0)
    slow, fast = FakeLink(1152.0), FakeLink(None)
    service = FakeService(clock, [slow, fast])
    param_protocol.install(service)
    request_list(service, slow)
    request_list(service, fast)
    service.run_until(60.0)
    n = len(service.registry)
    assert sorted(indexes(slow)) == list(range(n)) and sorted(indexes(fast)) == list(range(n))
