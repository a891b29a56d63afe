"""Percentiles of the loop's timing histograms against numpy on the same values."""

from __future__ import annotations

import numpy as np
import pytest

from hil.timing import Histogram


@pytest.mark.parametrize("scale_us", [5.0, 300.0, 40_000.0, 3_000_000.0])
def test_percentiles_match_numpy_to_the_bin_width(scale_us):
    rng = np.random.default_rng(1)
    values = rng.exponential(scale_us, size=20_000)
    h = Histogram()
    for v in values:
        h.add(float(v))
    for p in (50, 99, 99.9):
        exact = float(np.percentile(values, p, method="inverted_cdf"))
        width = 1.0 if exact < 100_000 else 1_000.0
        assert exact <= h.percentile(p) <= exact + width
    assert h.summary()["max"] == pytest.approx(values.max())
    assert h.count == len(values)


def test_nan_is_not_counted_and_empty_is_none():
    h = Histogram()
    assert h.percentile(50) is None
    h.add(float("nan"))
    assert h.count == 0
