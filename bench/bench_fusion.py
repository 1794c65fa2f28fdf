"""Per-sample update cost of each filter, in process, plain CPython floats (issue 5).

    python bench/bench_fusion.py [--seconds 60] [--repeat 3]

Feeds a seeded, synthetic 285.7 Hz recording (gyro, accelerometer and magnetometer in every row,
like BROAD) of slow tumbling; times `update()` alone and `update()` + `q_ned_sensor()`/`estimate()`.
Prints µs per sample (best of --repeat).
"""
from __future__ import annotations

import argparse
import math
import random
import time

from ahrs import quat
from ahrs.fusion.base import FILTER_NAMES, make_filter

FS_HZ = 1.0 / 0.0035


def synthetic(n: int, seed: int = 0):
    rng = random.Random(seed)
    q = (0.0, 1.0, 0.0, 0.0)
    rows = []
    dt = 1.0 / FS_HZ
    for k in range(n):
        t = k * dt
        w = (0.8 * math.sin(0.3 * t), 0.6 * math.sin(0.21 * t + 1.0), 0.9 * math.sin(0.17 * t + 2.0))
        q = quat.normalize(quat.mul(q, quat.from_axis_angle(w, math.sqrt(sum(x * x for x in w)) * dt)))
        qc = quat.conj(q)
        a = quat.rotate(qc, (0.0, 0.0, -9.81))
        m = quat.rotate(qc, (20.0, 0.0, 40.0))
        rows.append((t, tuple(x + rng.gauss(0, 0.003) for x in w), tuple(x + rng.gauss(0, 0.05) for x in a),
                     tuple(x + rng.gauss(0, 0.3) for x in m)))
    return rows


def bench(name: str, rows, with_output: bool) -> float:
    f = make_filter(name)
    update = f.update
    out = getattr(f, "q_ned_sensor", None) or (lambda: f.estimate().q_ned_sensor)
    t0 = time.perf_counter()
    if with_output:
        for t, g, a, m in rows:
            update(t, g, a, m)
            out()
    else:
        for t, g, a, m in rows:
            update(t, g, a, m)
    return (time.perf_counter() - t0) / len(rows) * 1e6


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seconds", type=float, default=60.0)
    p.add_argument("--repeat", type=int, default=3)
    args = p.parse_args()
    rows = synthetic(int(args.seconds * FS_HZ))
    print(f"{len(rows)} samples at {FS_HZ:.1f} Hz (gyro + accel + mag every sample)")
    for name in FILTER_NAMES:
        up = min(bench(name, rows, False) for _ in range(args.repeat))
        both = min(bench(name, rows, True) for _ in range(args.repeat))
        print(f"{name:12s} update {up:6.2f} us/sample   update + quaternion out {both:6.2f} us/sample")
    f = make_filter()
    t0 = time.perf_counter()
    for _ in range(100000):
        f.estimate()
    print(f"estimate() (Estimate dataclass) {(time.perf_counter() - t0) * 10:.2f} us per call")


if __name__ == "__main__":
    main()
