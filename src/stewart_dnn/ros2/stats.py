"""What ``/diagnostics`` reports of the ticks: their periods (a ring of the last
:data:`PERIODS`) and the largest ``|τ_i|/η_i`` since the last report."""

from __future__ import annotations

import numpy as np

__all__ = ["TickStats", "PERIODS"]

PERIODS = 4096  # tick periods kept: seconds at any rate the node runs


class TickStats:
    """Tick periods and the largest command ratio, written by the tick, read by the report."""

    def __init__(self) -> None:
        self._ring = np.zeros(PERIODS)
        self.ticks = 0
        self._last: float | None = None
        self._max_ratio = 0.0

    def tick(self, now: float) -> None:
        """A tick started at ``now`` (s, monotonic)."""
        if self._last is not None:
            self._ring[self.ticks % PERIODS] = now - self._last
        self._last = now
        self.ticks += 1

    def command(self, ratio: float) -> None:
        """A command of ``max_i |τ_i|/η_i = ratio`` was sent."""
        if ratio > self._max_ratio:
            self._max_ratio = ratio

    def take_max_ratio(self) -> float:
        """The largest ratio since the last call (then forgotten)."""
        out, self._max_ratio = self._max_ratio, 0.0
        return out

    def periods(self) -> tuple[float, float]:
        """The median and the 99th percentile (s) of the kept periods (NaN before two
        ticks)."""
        n = min(self.ticks - 1, PERIODS)
        if n < 1:
            return float("nan"), float("nan")
        kept = self._ring if n == PERIODS else self._ring[1:n + 1]
        p50, p99 = np.percentile(kept, [50.0, 99.0])
        return float(p50), float(p99)
