"""Percentiles of the loop's timing histograms against the sorted values themselves."""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
import pytest

from hil.loop.timing import Histogram


@pytest.mark.parametrize("scale_us", [5.0, 300.0, 40_000.0, 3_000_000.0])
def test_percentiles_match_numpy_to_the_bin_width(scale_us):
    rng = np.random.default_rng(1)
    values = rng.exponential(scale_us, size=20_000)
    h = Histogram()
    for v in values:
        h.add(float(v))
    ordered = np.sort(values)
    for p in (50, 99, 99.9):
        # nearest rank, in exact arithmetic (numpy's float n*p rounds 19980 up to 19981)
        exact = float(ordered[math.ceil(Fraction(len(values)) * Fraction(str(p)) / 100) - 1])
        width = 1.0 if exact < 100_000 else 1_000.0
        assert exact <= h.percentile(p) <= exact + width
    assert h.summary()["max"] == pytest.approx(values.max())
    assert h.count == len(values)


def test_nan_is_not_counted_and_empty_is_none():
    h = Histogram()
    assert h.percentile(50) is None
    h.add(float("nan"))
    assert h.count == 0
