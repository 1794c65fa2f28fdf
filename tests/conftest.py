"""Shared fixtures. MAVLink 2 for every pymavlink client (it defaults to 1 unless told)."""
import os

os.environ.setdefault("MAVLINK20", "1")
os.environ.setdefault("MAVLINK_DIALECT", "ardupilotmega")

from pathlib import Path  # noqa: E402

import pytest  # noqa: E402

from ahrs.clock import FakeClock  # noqa: E402

REPO = Path(__file__).resolve().parents[1]


def pytest_configure(config):
    """The installed package's pytest plugin (mavlink.testing.plugin) loads before this tree is on
    sys.path; under the `pytest` script a non-editable install would then be what gets tested."""
    import mavlink
    if Path(mavlink.__file__).resolve().parents[1] != REPO:
        raise pytest.UsageError(f"these tests would run the installed {mavlink.__file__}, not {REPO}: "
                                "run `python -m pytest` here, or `pip install -e .`")


@pytest.fixture
def clock():
    return FakeClock(100.0)
