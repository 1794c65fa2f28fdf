"""Sensor and AHRS health for SYS_STATUS and HEARTBEAT.system_status (reference/mavlink.md §2.4).

A sensor is healthy when its reads succeed, it delivered new data within `stale_s`, and every
extra check registered for it passes. The drivers' "stuck axis" heuristic is not used: it needs
sensor noise, and the noise-free simulator (`serve --imu sim`) trips it on every rest, so it
would flap the bit; `Health.add_check` can add it where the noise is known to be there. Extra checks are how other
parts of the unit (calibration, for example "gyro not calibrated") make a bit unhealthy without
touching this module:

    service.health.add_check("gyro", lambda: None if calibrated else "not calibrated")

The magnetometer's *enabled* bit says whether the AHRS is using it: when the filter has ignored
it for MAG_IGNORED_S without a break (a magnet nearby, or a compass still to be calibrated: its
field then changes with the orientation) the bit is cleared — the heading comes from the gyro
alone — and set again when the filter takes the field back. The sensor itself is not unwell, so
its health bit stays (as ArduPilot's compass health is the sensor's, not the fusion's);
`enabled_changes` tells the service when to say so.

The AHRS bit is healthy when the filter has converged and gyro and accelerometer are healthy.
Once converged, the filter restarting its accelerometer low-pass after a new calibration (a few
seconds in which it still sends a valid attitude, from the start-up mean) does not drop the bit.
`update()` returns the transitions since the last call, so the service can announce them.
"""
from __future__ import annotations

from typing import Callable

from mavlink.unit.sampler import SENSORS, Sampler

BITS = (*SENSORS, "ahrs")
STALE_PERIODS = 10               # no new data for this many nominal sample periods ...
STALE_MIN_S = 0.5                # ... and at least this long: the sensor is stale
MAG_IGNORED_S = 5.0              # the filter ignored the magnetometer this long without a break: not in use
FILTER_HOLD_S = 5.0              # the AHRS stays unhealthy this long after the filter dropped a sample


class Health:
    def __init__(self, sampler: Sampler, t_start_s: float):
        self.sampler = sampler
        rates = sampler.board.rates_hz
        self.stale_s = {n: max(STALE_MIN_S, STALE_PERIODS / max(rates.get(n, 1.0), 0.1)) for n in SENSORS}
        self._checks: dict[str, list[Callable[[], str | None]]] = {n: [] for n in BITS}
        self._t_start_s = t_start_s
        self.present: frozenset[str] = frozenset(BITS)
        self.enabled: frozenset[str] = frozenset(BITS)
        self.healthy: frozenset[str] = frozenset()
        self.reasons: dict[str, str] = {}
        self._filter_counts = (0, 0)       # the filter's (rejected, dt_clamped) at the last update
        self._mag_ignored_since_s: float | None = None
        self.enabled_changes: list[tuple[str, bool]] = []   # (bit, now enabled) at the last update
        self._filter_why: tuple[float, str] | None = None   # (until, reason): held FILTER_HOLD_S
        self._converged_once = False

    def add_check(self, bit: str, check: Callable[[], str | None]) -> None:
        """Register `check()`: while it returns a reason (text for the STATUSTEXT) the `bit`
        ("gyro", "accel", "mag", "ahrs") is unhealthy; None means healthy."""
        if bit not in self._checks:
            raise ValueError(f"unknown health bit {bit!r}; choose one of {', '.join(BITS)}")
        self._checks[bit].append(check)

    def _sensor_reason(self, name: str, now_s: float) -> str | None:
        latest = self.sampler.latest
        if name not in latest.healthy:
            return latest.errors.get(name, "read failed")
        last = latest.last_data_s.get(name, self._t_start_s)
        if now_s - last > self.stale_s[name]:
            return f"no data for {now_s - last:.1f} s"
        return None

    def update(self, now_s: float) -> list[tuple[str, bool, str]]:
        """Recompute; returns (bit, now_healthy, reason) for every bit that changed."""
        reasons: dict[str, str] = {}
        for name in SENSORS:
            why = self._sensor_reason(name, now_s)
            if why is None:
                why = self._failed_check(name)
            if why is not None:
                reasons[name] = why
        est = self.sampler.filter.estimate()
        # the filter's own flags (ahrs.fusion.guard): a period in which it dropped bad samples is
        # an unhealthy AHRS period; an ignored magnetometer an unhealthy mag. Clamped gaps are
        # counted (Estimate.dt_clamped) but not reported: start-up gives a few on every boot.
        rejected, clamped = est.rejected, est.dt_clamped
        new_rejected = rejected - self._filter_counts[0] if rejected >= self._filter_counts[0] else rejected
        self._filter_counts = (rejected, clamped)
        if new_rejected:
            self._filter_why = (now_s + FILTER_HOLD_S, f"bad samples dropped ({rejected} so far: not finite, "
                                                      f"or absurd)")
        elif self._filter_why is not None and now_s >= self._filter_why[0]:
            self._filter_why = None
        # A passing disturbance is the filter's job (it holds the heading on the gyro); one that
        # lasts is the user's to know: the magnetometer is then not in use (its enabled bit).
        if not est.mag_ignored:
            self._mag_ignored_since_s = None
        elif self._mag_ignored_since_s is None:
            self._mag_ignored_since_s = now_s
        unused = self._mag_ignored_since_s is not None and now_s - self._mag_ignored_since_s >= MAG_IGNORED_S
        enabled = frozenset(BITS) - ({"mag"} if unused else set())
        self.enabled_changes = [(b, b in enabled) for b in BITS if (b in enabled) != (b in self.enabled)]
        self.enabled = enabled
        self._converged_once = self._converged_once or est.converged
        if not est.converged and not self._converged_once:
            reasons["ahrs"] = "not converged"
        elif self._filter_why is not None:         # held, so one STATUSTEXT pair per FILTER_HOLD_S at most
            reasons["ahrs"] = self._filter_why[1]
        elif "gyro" in reasons or "accel" in reasons:
            reasons["ahrs"] = "needs gyro and accelerometer"
        elif (why := self._failed_check("ahrs")) is not None:
            reasons["ahrs"] = why
        healthy = frozenset(b for b in BITS if b not in reasons)
        changes = [(b, b in healthy, reasons.get(b, "")) for b in BITS
                   if (b in healthy) != (b in self.healthy)]
        self.healthy, self.reasons = healthy, reasons
        return changes

    def _failed_check(self, bit: str) -> str | None:
        """The reason of the first extra check of `bit` that fails, or None."""
        for check in self._checks[bit]:
            why = check()
            if why is not None:
                return why
        return None

    @property
    def sensors_ok(self) -> bool:
        return all(n in self.healthy for n in SENSORS)
