"""Sample times on the chip's own clock: its output rate measured on line (issue 16).

The chips stamp nothing (reference/minimu9.md §7) and their oscillators are off nominal by a few
percent (the L3GD20H's "100 Hz" is 94.7 Hz). What the host does know, exactly when samples come
through a FIFO or data-ready, is how many samples the chip has made, and when it read them:
sample k exists at phase + k·T, and a read at t_read that finds sample k as the newest obeys

    0 <= t_read - (phase + k·T) < T        (the newest sample is less than one period old)

however late the read was. So the read times against the cumulative count lie in a band one
period wide around a straight line whose slope is the true period T: scheduling jitter, a stalled
reader or a FIFO burst move points inside the band, never out of it.

`SampleClock` fits that line: the slope by least squares over an exponentially forgotten window
(`TAU_S`), the phase by the lower edge of the band (the least-late read of the last `PHASE_S`),
and stamps sample k at phase + k·T, never later than the read. Until it has `WARMUP_S` of
history, or with `estimate=False` (the behaviour before issue 16, kept for the benchmark), it
stamps at the nominal period back from the read time. A count the reader cannot know (a sensor
without FIFO that overran) is taken from the elapsed time at the current estimate.
"""
from __future__ import annotations

import math
from collections import deque

TAU_S = 60.0                 # memory of the slope fit
WARMUP_S = 2.0               # history needed before the estimate is used
PHASE_S = 1.0                # window of the band's lower edge
MAX_ERROR = 0.15             # the estimate stays within ±15 % of nominal (oscillators: a few %)


class SampleClock:
    """Stamps the samples of one sensor. `read(t_read_s, n)` → n stamps, oldest first."""

    def __init__(self, nominal_hz: float, estimate: bool = True):
        self.nominal_period_s = 1.0 / float(nominal_hz)
        self.estimate = estimate
        self._period_s = self.nominal_period_s        # survives a restart: same oscillator
        self.restart()

    def restart(self) -> None:
        """Forget the count and phase (after a (re)configuration: the chip starts again)."""
        self._k = -1                                 # index of the newest sample so far
        self._t0_s: float | None = None              # first read (origin of the fit)
        self._last_t_s: float | None = None
        self._last_stamp_s: float | None = None
        self._last_poll_s = -math.inf
        self._sums = [0.0] * 5                       # Σw, Σw·x, Σw·y, Σw·x², Σw·x·y
        self._edge: deque[tuple[float, int]] = deque()     # (t_read, newest k) of the last PHASE_S

    @property
    def period_s(self) -> float:
        """The measured sample period (the nominal one until there is enough history)."""
        return self._period_s if self.estimate else self.nominal_period_s

    @property
    def rate_hz(self) -> float:
        return 1.0 / self.period_s

    @property
    def warmed_up(self) -> bool:
        return (self.estimate and self._t0_s is not None and self._last_t_s is not None
                and self._last_t_s - self._t0_s >= WARMUP_S)

    def made_since(self, t_read_s: float) -> int:
        """Samples the chip has made since the last read, judged from the time: for a sensor
        without a FIFO, which can only say "at least one" (and maybe "overrun"). On the measured
        line the newest sample is less than a period old, so the count is the whole periods since
        the last stamp; before that, the nearest whole number of periods since the last read."""
        if self._last_stamp_s is None:
            return 1
        T = self.period_s * (1 - MAX_ERROR) if not self.warmed_up else self._period_s
        if self.warmed_up:
            n = int(math.floor((t_read_s - self._last_stamp_s) / T + 0.2))
        else:
            n = int(round((t_read_s - self._last_t_s) / T))
        # no more than could have come since the previous look at the chip, found empty or not
        at_most = int(math.floor((t_read_s - self._last_poll_s) / T)) + 1
        return max(1, min(n, at_most))

    def read(self, t_read_s: float, n: int, made: int | None = None) -> list[float]:
        """Stamps of the newest `n` of the `made` (default n) samples the chip made since the
        last read, which was at most one period before `t_read_s`'s newest sample."""
        made = n if made is None else max(made, n)
        if made <= 0:
            self._last_poll_s = t_read_s             # an empty look: nothing new before this
            return []
        self._last_poll_s = t_read_s
        self._k += made
        k = self._k
        if self._t0_s is None:
            self._t0_s = t_read_s
        self._fit(t_read_s, k)
        self._last_t_s = t_read_s
        if not self.warmed_up:
            stamps = [t_read_s - (n - 1 - i) * self.period_s for i in range(n)]
        else:
            T = self._period_s
            phase = min(t - kk * T for t, kk in self._edge)      # the band's lower edge
            stamps = [min(t_read_s, phase + (k - n + 1 + i) * T) for i in range(n)]
        self._last_stamp_s = stamps[-1]
        return stamps

    # -- the fit ------------------------------------------------------------------------------------
    def _fit(self, t_s: float, k: int) -> None:
        T0 = self.nominal_period_s
        x = float(k)
        y = t_s - self._t0_s - k * T0                 # small: the drift off the nominal line
        s = self._sums
        if self._last_t_s is not None:
            decay = math.exp(-(t_s - self._last_t_s) / TAU_S)
            for i in range(5):
                s[i] *= decay
        s[0] += 1.0
        s[1] += x
        s[2] += y
        s[3] += x * x
        s[4] += x * y
        self._edge.append((t_s, k))
        while self._edge and t_s - self._edge[0][0] > PHASE_S:
            self._edge.popleft()
        var = s[3] * s[0] - s[1] * s[1]
        if self.estimate and t_s - self._t0_s >= WARMUP_S and var > 0.0:
            slope = (s[4] * s[0] - s[1] * s[2]) / var     # seconds per sample off T0
            T = T0 + slope
            self._period_s = min(T0 * (1 + MAX_ERROR), max(T0 * (1 - MAX_ERROR), T))
