"""Fixtures shared by the MAVLink tests: a unit on a still, tilted board streaming to a ground station."""
from __future__ import annotations

import math

import pytest

from ahrs import frames, quat
from ahrs.sim.errors import ErrorModel
from ahrs.sim.motion import Still
from tests.support.unit import gcs_listening, gcs_port, running_unit

# Board tilted 10° roll, -5° pitch, heading 40° (FRD body), expressed as the sensor's orientation.
Q_BODY = quat.from_euler_zyx(math.radians(10), math.radians(-5), math.radians(40))
Q_SENSOR = quat.mul(Q_BODY, quat.conj(frames.mounting(0)))


@pytest.fixture
def unit_and_gcs():
    """A running unit (noise-only sensors, held at Q_SENSOR) sending to a listening pymavlink GCS."""
    gcs = gcs_listening()
    with running_unit([f"udpout:127.0.0.1:{gcs_port(gcs)}"], motion=Still(Q_SENSOR),
                      errors=ErrorModel.noise_only()) as unit:
        yield unit, gcs
    gcs.close()
