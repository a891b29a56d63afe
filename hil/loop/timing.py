"""Loop timing statistics in bounded memory: histograms of microseconds.

A 10-minute soak at 2 kHz is 1.2 million ticks; histograms keep the percentiles whatever
the length of the run (the per-tick values are in signals.csv anyway): 1 us bins up to
100 ms, then 1 ms bins up to 100 s, then one overflow bin (reported as the maximum).
"""

from __future__ import annotations

import math

FINE_MAX_US = 100_000  # 1 us bins below this
COARSE_BIN_US = 1_000
COARSE_MAX_US = 100_000_000  # 1 ms bins below this


class Histogram:
    """Counts of values in microseconds; percentiles exact to the bin width."""

    def __init__(self) -> None:
        self._fine = [0] * FINE_MAX_US
        self._coarse = [0] * ((COARSE_MAX_US - FINE_MAX_US) // COARSE_BIN_US)
        self._overflow = 0
        self.count = 0
        self.max_value = -math.inf
        self.min_value = math.inf

    def add(self, value_us: float) -> None:
        if value_us != value_us:  # NaN: nothing measured this tick
            return
        self.count += 1
        if value_us > self.max_value:
            self.max_value = value_us
        if value_us < self.min_value:
            self.min_value = value_us
        if value_us < FINE_MAX_US:
            self._fine[int(value_us) if value_us > 0 else 0] += 1
        elif value_us < COARSE_MAX_US:
            self._coarse[int(value_us - FINE_MAX_US) // COARSE_BIN_US] += 1
        else:
            self._overflow += 1

    def percentile(self, p: float) -> float | None:
        """Upper edge of the bin holding the p-th percentile (capped at the maximum)."""
        if self.count == 0:
            return None
        target = max(1, math.ceil(self.count * p / 100.0 - 1e-9))  # the nearest-rank sample
        seen = 0
        for i, n in enumerate(self._fine):
            seen += n
            if n and seen >= target:
                return float(min(i + 1, self.max_value))
        for i, n in enumerate(self._coarse):
            seen += n
            if n and seen >= target:
                return float(min(FINE_MAX_US + (i + 1) * COARSE_BIN_US, self.max_value))
        return self.max_value

    def summary(self) -> dict[str, float | int | None]:
        return {
            "count": self.count,
            "p50": self.percentile(50),
            "p99": self.percentile(99),
            "p99.9": self.percentile(99.9),
            "max": self.max_value if self.count else None,
        }
