"""Level trim in the mounting: a board tilted on a level vehicle reads level once trimmed, for any
mounting orientation (the trim is measured in the flat-board frame, frames.flat_from_sensor)."""
import math

import numpy as np
import pytest

from ahrs import frames, quat
from ahrs.calibration.level import fit_level_trim

G = 9.80665


@pytest.mark.parametrize("orientation", sorted(frames.ORIENTATIONS))
@pytest.mark.parametrize("tilt_deg", [(4.0, -3.0), (-7.5, 2.0)])
def test_trim_from_a_level_fit_levels_the_body(orientation, tilt_deg):
    q_vehicle = quat.from_euler_zyx(0.0, 0.0, math.radians(30))
    tilt = quat.from_euler_zyx(math.radians(tilt_deg[0]), math.radians(tilt_deg[1]), 0.0)
    q_ned_sensor = quat.mul(quat.mul(q_vehicle, tilt), quat.conj(frames.mounting(orientation)))
    up = quat.rotate(quat.conj(q_ned_sensor), (0.0, 0.0, -G))
    fit = fit_level_trim(np.array([quat.rotate(frames.flat_from_sensor(orientation), up)] * 60))
    assert fit.ok
    q = frames.body_attitude(q_ned_sensor, frames.trimmed_mounting(orientation, fit.roll_rad, fit.pitch_rad))
    roll, pitch, yaw = quat.to_euler_zyx(q)
    assert (math.degrees(roll), math.degrees(pitch)) == pytest.approx((0.0, 0.0), abs=1e-6)
    assert math.degrees(yaw) == pytest.approx(30.0, abs=0.5)


@pytest.mark.parametrize("orientation", sorted(frames.ORIENTATIONS))
def test_zero_trim_is_the_plain_mounting(orientation):
    assert quat.angle_between(frames.trimmed_mounting(orientation, 0.0, 0.0),
                              frames.mounting(orientation)) < 1e-9
