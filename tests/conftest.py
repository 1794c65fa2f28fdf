"""Shared fixtures. MAVLink 2 for every pymavlink client (it defaults to 1 unless told)."""
import os

os.environ.setdefault("MAVLINK20", "1")
os.environ.setdefault("MAVLINK_DIALECT", "ardupilotmega")

import pytest  # noqa: E402

from ahrs.clock import FakeClock  # noqa: E402


@pytest.fixture
def clock():
    return FakeClock(100.0)
