"""Loop timing statistics in bounded memory: a 1 us histogram per quantity.

A 10-minute soak at 2 kHz is 1.2 million ticks; a histogram keeps the percentiles exact
to 1 us whatever the length of the run (the per-tick values are in signals.csv anyway).
"""

from __future__ import annotations

import math


class Histogram:
    """Counts of integer microseconds in [0, max_us]; larger values go to the last bin."""

    def __init__(self, max_us: int = 100_000) -> None:
        self._bins = [0] * (max_us + 1)
        self._max_us = max_us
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
        i = int(value_us) if value_us > 0 else 0
        self._bins[i if i < self._max_us else self._max_us] += 1

    def percentile(self, p: float) -> float | None:
        """Smallest bin edge below which ``p`` % of the values lie (None when empty)."""
        if self.count == 0:
            return None
        target = math.ceil(self.count * p / 100.0)
        seen = 0
        for i, n in enumerate(self._bins):
            seen += n
            if seen >= target and n:
                return float(min(i + 1, self.max_value)) if i < self._max_us else self.max_value
        return self.max_value

    def summary(self) -> dict[str, float | int | None]:
        return {
            "count": self.count,
            "p50": self.percentile(50),
            "p99": self.percentile(99),
            "p99.9": self.percentile(99.9),
            "max": self.max_value if self.count else None,
        }
