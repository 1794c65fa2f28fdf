"""A magnet fixed to the board for a while: its offset learned while it is there, dropped when it goes.

A magnet or a piece of steel fixed to the board (a phone, a tool, a battery; BROAD trial 34, a
magnet 3 cm from the IMU) adds a constant offset d in the sensor frame, as a hard iron does: as
the board turns, the field stays on a sphere |m - d| = |e| of the earth field's strength around
it. The norm/dip test rejects such a field (as VQF's does), so the heading runs on the gyro alone
for as long as the magnet stays: on the board replays of 34 that is 55 s and 6° of drift.

While the field is rejected and the board moves, its samples feed a sphere fit of their own
(`hard_iron.HardIronEstimator` over a short window, with its gates: rotation coverage, variance
explained, a fit that stands still). A fit is engaged only when its sphere has the radius of the
reference field (within the norm test's threshold): a body-fixed offset leaves the earth field's
strength unchanged, where a magnet in the room or a field gradient does not. The field minus
the engaged offset sets the heading where it passes the norm/dip test itself.

The fit is dropped when the field as it is passes the test again and the compensated one does
not (the magnet went), and it starts over at the next disturbance. It never reaches the
persistent hard-iron estimate, which is the calibration's residual (hard_iron.py).
"""
from __future__ import annotations

import math

from ..types import Vec3
from .hard_iron import HardIronEstimator


class AttachedMagnet:
    def __init__(self, tau_s: float = 20.0, norm_th: float = 0.1, coverage: float = 0.03,
                 min_explained: float = 0.5, min_frac: float = 0.05, confirm_s: float = 3.0,
                 still_frac: float = 0.06, min_span_s: float = 5.0):
        self.norm_th = norm_th
        self._fit = HardIronEstimator(tau_s, coverage=coverage, max_frac=math.inf, follow_s=0.0,
                                      min_span_s=min_span_s, min_explained=min_explained, min_frac=min_frac,
                                      confirm_s=confirm_s, still_frac=still_frac, rest_tol=math.inf,
                                      min_observable=3)
        self._fed = False

    def reset(self) -> None:
        if self._fed:
            self._fit.reset()
            self._fed = False

    def add(self, m: Vec3, dt_s: float) -> None:
        """A rejected field of the moving board (hard iron removed, filter units)."""
        self._fit.add(m, dt_s)
        self._fed = True

    def offset(self, ref_norm: float) -> Vec3 | None:
        """The offset to remove, when a fit was taken whose sphere has the reference's radius."""
        fit = self._fit
        if fit.accepted and abs(fit.radius - ref_norm) <= self.norm_th * ref_norm:
            return fit.offset
        return None

    @property
    def learned(self) -> bool:
        """A fit was taken in this disturbance (whether or not its radius matched)."""
        return self._fit.accepted > 0
