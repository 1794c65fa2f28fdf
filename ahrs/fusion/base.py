"""The filter interface and the factory that picks a filter by name.

A filter keeps no I/O and reads no clock: every sensor value arrives with its own time stamp,
and each of gyro, accelerometer and magnetometer may be missing from a call (different rates).
"""
from __future__ import annotations

from typing import Any, Protocol

from ..types import Estimate, Vec3


class OrientationFilter(Protocol):
    name: str

    def update(self, t_s: float, gyro_rad_s: Vec3 | None, accel_m_s2: Vec3 | None,
               mag_gauss: Vec3 | None) -> None:
        """Feed the sensor values taken at `t_s` (sensor frame; the filters work in any consistent
        magnetometer unit, the unit feeds gauss). Bad samples are dropped and counted, never raised."""
        ...

    def estimate(self) -> Estimate:
        """The current orientation: q_ned_sensor relative to magnetic north."""
        ...

    def reset(self) -> None:
        """Forget the state; the next samples start the filter again from rest."""
        ...

    # Optional: `set_ranges(gyro_rad_s, accel_m_s2)` — the configured full scales (saturation).
    # Optional: `recalibrated(sensors: Iterable[str])` — a sensor's calibration changed ("gyro",
    # "accel", "mag"); forget what was learned from the old one. Callers fall back to reset().


def _quaternion(**settings: Any) -> OrientationFilter:
    from .quaternion import QuaternionFilter, QuaternionSettings
    return QuaternionFilter(QuaternionSettings(**settings))


def _paper(**settings: Any) -> OrientationFilter:
    from .paper import PaperFilter, PaperSettings
    return PaperFilter(PaperSettings(**settings))


_FACTORIES = {"quaternion": _quaternion, "paper": _paper}
FILTER_NAMES: tuple[str, ...] = tuple(_FACTORIES)
DEFAULT_FILTER = "quaternion"


def make_filter(name: str = DEFAULT_FILTER, **settings: Any) -> OrientationFilter:
    """Build the filter called `name` with keyword settings (see each filter's Settings)."""
    try:
        factory = _FACTORIES[name]
    except KeyError:
        raise ValueError(f"unknown filter {name!r}; choose one of {', '.join(FILTER_NAMES)}") from None
    return factory(**settings)
