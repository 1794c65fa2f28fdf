"""Detection names the bus and every address probed when nothing answers."""
import pytest

from ahrs.drivers.minimu9 import detect
from ahrs.errors import SensorNotFound
from ahrs.sim.bus import SimI2CBus


def test_empty_bus_names_bus_and_addresses():
    with pytest.raises(SensorNotFound) as err:
        detect(SimI2CBus({}, name="/dev/i2c-7"))
    text = str(err.value)
    assert "/dev/i2c-7" in text
    for addr in ("0x69", "0x68", "0x18", "0x19", "0x1E"):
        assert addr in text
