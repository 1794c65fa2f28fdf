"""Soak (issue 9 "Load"): run `minimu-ahrs serve` for a bounded time under steady load and report
that memory and CPU stay flat, and the ATTITUDE rate holds.

    python bench/soak.py --seconds 120            # real time, a subprocess unit
    python bench/soak.py --sim-hours 2            # simulated time (FakeClock), faults and hostile
                                                  # input mixed in; memory: RSS and live objects

Real mode load: two ground stations watching ATTITUDE (one sends PARAM_REQUEST_LIST every 5 s), and
a third station sending PARAM_REQUEST_READ/commands at ~200 Hz. RSS (VmRSS) and CPU (utime+stime
from /proc) of the unit are sampled every --every seconds after a warm-up. Exit 1 if RSS grew by
more than 10 % + 2 MiB from the first sample after warm-up to the last, or the CPU of the last
third exceeds the first third's by more than 5 points, or ATTITUDE left 5 % of its setting.
"""
from __future__ import annotations

import argparse
import os
import socket
import subprocess
import sys
import threading
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)
os.environ.setdefault("MAVLINK20", "1")

from pymavlink.dialects.v20 import ardupilotmega as M  # noqa: E402

from tests.support.loadgen import Watcher  # noqa: E402

TICK_S = os.sysconf("SC_CLK_TCK")


def _free_port() -> int:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def _rss_kib(pid: int) -> int:
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    return 0


def _cpu_s(pid: int) -> float:
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / TICK_S


def real(args) -> int:
    port = _free_port()
    env = dict(os.environ, PYTHONPATH=ROOT, MAVLINK20="1")
    proc = subprocess.Popen([sys.executable, "-m", "mavlink", "--no-config", "serve", "--imu", "sim",
                             "--mavlink", f"udpin:127.0.0.1:{port}", "--state-dir", "none"],
                            cwd=ROOT, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    stop = threading.Event()
    watchers = [Watcher(port, sysid=250), Watcher(port, sysid=251)]
    busy = Watcher(port, sysid=252)

    def chatter():
        n = 0
        msgs = [M.MAVLink_param_request_read_message(1, 1, b"", 5),
                M.MAVLink_command_long_message(1, 1, 520, 0, 1, 0, 0, 0, 0, 0, 0),
                M.MAVLink_command_long_message(1, 1, 512, 0, 30, 0, 0, 0, 0, 0, 0)]
        next_s = time.monotonic()
        while not stop.wait(max(0.0, next_s - time.monotonic())):
            busy.send(msgs[n % len(msgs)])
            n += 1
            next_s += 0.005
            if n % 1000 == 0:
                watchers[0].send(M.MAVLink_param_request_list_message(1, 1))

    samples = []
    try:
        t_chat = threading.Thread(target=chatter, daemon=True)
        t_chat.start()
        listeners = [threading.Thread(target=w.listen, args=(args.seconds,), daemon=True) for w in (*watchers, busy)]
        for t in listeners:
            t.start()
        t0 = time.monotonic()
        next_s = t0 + args.warmup
        while time.monotonic() < t0 + args.seconds and proc.poll() is None:
            stop.wait(max(0.0, next_s - time.monotonic()))
            samples.append((time.monotonic() - t0, _rss_kib(proc.pid), _cpu_s(proc.pid)))
            next_s += args.every
        alive = proc.poll() is None
        for t in listeners:
            t.join()
    finally:
        stop.set()
        proc.terminate()
        proc.wait(timeout=10)
    if len(samples) < 4:
        print("too short a run for a verdict")
        return 1
    print("   t s   RSS KiB   CPU % (since the previous sample)")
    cpu_pct = []
    for (t1, r1, c1), (t0_, _, c0) in zip(samples[1:], samples[:-1]):
        cpu_pct.append(100 * (c1 - c0) / (t1 - t0_))
        print(f"{t1:6.0f} {r1:9d} {cpu_pct[-1]:7.1f}")
    third = max(1, len(cpu_pct) // 3)
    first_cpu, last_cpu = sum(cpu_pct[:third]) / third, sum(cpu_pct[-third:]) / third
    rss0, rss1 = samples[0][1], samples[-1][1]
    hz = [w.attitude_hz() for w in watchers]
    ok_mem = rss1 <= rss0 * 1.10 + 2048
    ok_cpu = last_cpu <= first_cpu + 5
    ok_rate = all(abs(h - 25.0) <= 1.25 for h in hz)
    print(f"soak {args.seconds:.0f} s: RSS {rss0} -> {rss1} KiB ({rss1 - rss0:+d}), max {max(s[1] for s in samples)}; "
          f"CPU {first_cpu:.1f} % first third, {last_cpu:.1f} % last third; ATTITUDE "
          + ", ".join(f"{h:.2f}" for h in hz) + " Hz"
          f"; unit alive {alive}: " + ("FLAT" if ok_mem and ok_cpu and ok_rate and alive else "NOT FLAT"))
    return 0 if ok_mem and ok_cpu and ok_rate and alive else 1


def simulated(args) -> int:
    import gc
    import random
    import tempfile

    from tests.support import fuzzgen
    from tests.support.fakeunit import Rig

    rng = random.Random(args.seed)
    with tempfile.TemporaryDirectory() as d:
        rig = Rig(seed=args.seed, state_dir=d)
        target_peer = 0
        inputs = fuzzgen.datagrams(args.seed, 10 ** 9)
        faults = 0
        rows = []
        minutes = int(args.sim_hours * 60)
        for minute in range(minutes):
            if minute % 5 == 2:                         # a fault episode every 5 minutes
                role = rng.choice(("gyro", "accel", "mag"))
                f = rig.sim.faults(role)
                kind = rng.choice(("nack", "gone", "stuck", "saturate"))
                {"nack": lambda: setattr(f, "nack_rate", 0.3), "gone": lambda: setattr(f, "present", False),
                 "stuck": lambda: setattr(f, "stuck_axis", 1), "saturate": lambda: setattr(f, "saturate_axis", 0)}[kind]()
                faults += 1
            for _ in range(6):                          # 10 s chunks, 50 hostile inputs each
                for _ in range(50):
                    rig.service.receive(rig.service.links[0], target_peer % 3, next(inputs)[1])
                    target_peer += 1
                rig.run(10.0)
                rig.log.clear()
                for own in rig.link_logs:              # the rig's per-link copies too
                    own.clear()
            rig.sim.clear_faults()
            if minute % 10 == 9:
                gc.collect()
                rows.append((minute + 1, _rss_kib(os.getpid()), len(gc.get_objects())))
                print(f"{minute + 1:5d} min simulated: RSS {rows[-1][1]:7d} KiB, {rows[-1][2]} live objects",
                      flush=True)
        rig.service.close()
    if len(rows) < 3:
        print("too short a run for a verdict (at least 30 simulated minutes)")
        return 1
    base = rows[1]                                     # after the first 20 minutes (warm-up)
    grow_kib, grow_obj = rows[-1][1] - base[1], rows[-1][2] - base[2]
    ok = grow_kib <= 0.05 * base[1] + 1024 and grow_obj <= 0.02 * base[2] + 2000
    print(f"simulated {args.sim_hours} h: {faults} fault episodes, {target_peer} hostile inputs; from minute "
          f"{base[0]} to {rows[-1][0]}: RSS {base[1]} -> {rows[-1][1]} KiB ({grow_kib:+d}), live objects "
          f"{base[2]} -> {rows[-1][2]} ({grow_obj:+d}): " + ("FLAT" if ok else "NOT FLAT"))
    return 0 if ok else 1


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seconds", type=float, default=120.0, help="real-time run length (default 120)")
    p.add_argument("--warmup", type=float, default=10.0)
    p.add_argument("--every", type=float, default=5.0, help="sampling period, s")
    p.add_argument("--sim-hours", type=float, default=0.0, help="instead: this many simulated hours (FakeClock)")
    p.add_argument("--seed", type=int, default=1)
    args = p.parse_args(argv)
    return simulated(args) if args.sim_hours else real(args)


if __name__ == "__main__":
    sys.exit(main())
