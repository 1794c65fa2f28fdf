"""The on-line hard-iron estimator (ahrs/fusion/hard_iron.py): learns what rotation covers, bounded."""
from __future__ import annotations

import math

import numpy as np
import pytest

from ahrs import quat
from ahrs.fusion.hard_iron import HardIronEstimator

FIELD_NED = (0.16, 0.0, 0.42)            # gauss: 16 µT horizontal as the figure


def _feed(est, offset, axes, seconds=120.0, rate_hz=50.0, seed=0):
    """A board turning about `axes` (sensor frame) with a constant offset and a little noise."""
    rng = np.random.default_rng(seed)
    q = (1.0, 0.0, 0.0, 0.0)
    dt = 1.0 / rate_hz
    for k in range(int(seconds * rate_hz)):
        t = k * dt
        w = [0.0, 0.0, 0.0]
        for i, a in enumerate(axes):
            w[a] = 0.8 * math.sin(0.3 * t + i)      # rad/s, smooth
        n = math.sqrt(w[0] ** 2 + w[1] ** 2 + w[2] ** 2)
        if n > 0.0:
            q = quat.normalize(quat.mul(q, quat.from_axis_angle((w[0] / n, w[1] / n, w[2] / n), n * dt)))
        b = quat.rotate(quat.conj(q), FIELD_NED)
        m = tuple(b[i] + offset[i] + rng.normal(0.0, 0.003) for i in range(3))
        est.add(m, dt)
    return est


def test_full_rotation_learns_the_offset():
    est = _feed(HardIronEstimator(), (0.02, -0.025, 0.01), axes=(0, 1, 2))
    assert est.observable == 3
    assert est.offset == pytest.approx((0.02, -0.025, 0.01), abs=0.004)


def test_turns_about_one_axis_leave_that_axis_alone():
    est = _feed(HardIronEstimator(), (0.02, -0.025, 0.03), axes=(2,))     # yaw only (flat board)
    assert est.observable == 2
    assert est.offset[0] == pytest.approx(0.02, abs=0.004)
    assert est.offset[1] == pytest.approx(-0.025, abs=0.004)
    assert abs(est.offset[2]) < 0.005                                    # unobservable: not learned


def test_no_rotation_learns_nothing():
    est = _feed(HardIronEstimator(), (0.02, -0.025, 0.01), axes=())
    assert est.observable == 0 and est.accepted == 0
    assert est.offset == (0.0, 0.0, 0.0)


def test_the_offset_is_bounded():
    est = _feed(HardIronEstimator(max_frac=0.25), (0.3, 0.0, 0.0), axes=(0, 1, 2))   # |h| 0.67 r
    r = math.hypot(*FIELD_NED)
    assert math.hypot(*est.offset) == pytest.approx(0.25 * r, rel=0.05)


def test_reset_forgets():
    est = _feed(HardIronEstimator(), (0.02, -0.025, 0.01), axes=(0, 1, 2), seconds=30.0)
    est.reset()
    assert est.offset == (0.0, 0.0, 0.0) and est.accepted == 0
