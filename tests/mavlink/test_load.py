"""Load (issue 9): several ground stations at once, one flooding PARAM_REQUEST_LIST and commands;
the ATTITUDE rate the others see stays within 5 % of its setting. A UDP peer that goes away does
not disturb the rest. Real threads and sockets; rates measured by the unit's own time_boot_ms."""
from __future__ import annotations

import threading

from tests.support.unit import running_unit
from tests.support.loadgen import Watcher, flood_process

SETTING_HZ = 25.0          # SR_ATTITUDE default


def test_attitude_rate_holds_while_one_station_floods():
    with running_unit(["udpin:127.0.0.1:0"], seed=7) as unit:
        port = unit.link_port()
        flooder = flood_process(port, 5.0)
        watchers = [Watcher(port, sysid=255 - i) for i in range(3)]
        threads = [threading.Thread(target=w.listen, args=(4.0,)) for w in watchers]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        sent = int(flooder.communicate(timeout=30)[0].split()[-1])
        assert unit.thread.is_alive()
        print(f"flood {sent} frames; ATTITUDE " + ", ".join(f"{w.attitude_hz():.2f}" for w in watchers) + " Hz")
        for w in watchers:
            hz = w.attitude_hz()
            assert abs(hz - SETTING_HZ) <= 0.05 * SETTING_HZ, f"ATTITUDE at {hz:.2f} Hz under a flood of {sent} frames"
            assert w.counts.get("HEARTBEAT", 0) >= 3
        assert sent > 2000, "the flood was a flood"
        for w in watchers:
            w.close()


def test_a_peer_that_goes_away_does_not_disturb_the_others():
    with running_unit(["udpin:127.0.0.1:0"], seed=8) as unit:
        port = unit.link_port()
        gone = Watcher(port, sysid=240)
        stay = Watcher(port, sysid=241)
        gone.listen(0.5)
        gone.close()                       # its port now answers ICMP "unreachable"
        stay.listen(3.0)
        assert abs(stay.attitude_hz() - SETTING_HZ) <= 0.05 * SETTING_HZ
        assert unit.thread.is_alive()
        stay.close()
