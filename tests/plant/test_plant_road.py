"""ISO 8608 profiles against the class lines, and the hull model's magnitudes."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.signal import welch

from plant.road import GD_N0_M3, gd, hull_motion, iso8608_profile, rms


@pytest.mark.parametrize("road_class", ["D", "E"])
def test_profile_psd_inside_the_class_band(road_class):
    dx = 0.05
    z = iso8608_profile(road_class, 4000.0, dx, seed=7)
    n, pxx = welch(z, fs=1.0 / dx, nperseg=4096)  # one-sided PSD, m³ (m²/(cycle/m))
    band = (n >= 0.05) & (n <= 2.0)
    ratio = pxx[band] / gd(road_class, n[band])
    assert np.all(ratio > 0.5) and np.all(ratio < 2.0), (ratio.min(), ratio.max())
    # and the geometric mean sits on the class line, not at a class limit
    assert_allclose(np.exp(np.mean(np.log(ratio))), 1.0, rtol=0.15)


def test_class_d_rms_over_the_band_is_30_mm():
    # analytic: √(∫ Gd dn) = √(Gd(n0)·n0²·(1/0.011 − 1/2.83)) = 30.5 mm
    expect = math.sqrt(GD_N0_M3["D"] * 0.1**2 * (1 / 0.011 - 1 / 2.83))
    assert_allclose(expect, 0.0305, rtol=0.01)
    got = np.mean([rms(iso8608_profile("D", 3000.0, 0.1, seed=s)) for s in range(8)])
    assert_allclose(got, expect, rtol=0.08)


def test_profile_is_deterministic_and_seeded():
    a = iso8608_profile("C", 100.0, 0.1, seed=1)
    assert_allclose(a, iso8608_profile("C", 100.0, 0.1, seed=1), rtol=0, atol=0)
    assert not np.allclose(a, iso8608_profile("C", 100.0, 0.1, seed=2))
    with pytest.raises(ValueError, match="road_class"):
        iso8608_profile("Z", 100.0, 0.1, seed=1)


# PAPER-NOTES estimates (single, fully coherent profile): D20 1.5, D30 2.2, E20 3.1, E30 4.5
# °/s. This model's partial left/right coherence gives ~0.88× of them (docs/excitation.md).
@pytest.mark.parametrize("road_class, speed, notes_deg_s", [("D", 20, 1.5), ("D", 30, 2.2),
                                                             ("E", 20, 3.1), ("E", 30, 4.5)])
def test_hull_pitch_rate_rms_near_the_estimates(road_class, speed, notes_deg_s):
    r = np.mean([rms(hull_motion(road_class, speed, 30.0, 0.005, s).pitch_rate_rad_s)
                 for s in range(4)])
    assert 0.7 * notes_deg_s < math.degrees(r) < 1.15 * notes_deg_s


def test_hull_rates_are_the_derivatives_of_the_angles():
    h = hull_motion("E", 30, 5.0, 1e-3, seed=3)
    for ang, rate, acc in ((h.pitch_rad, h.pitch_rate_rad_s, h.pitch_acc_rad_s2),
                           (h.yaw_rad, h.yaw_rate_rad_s, h.yaw_acc_rad_s2)):
        d = np.gradient(ang, 1e-3)
        assert_allclose(d[5:-5], rate[5:-5], atol=2e-3 * np.abs(rate).max())
        dd = np.gradient(rate, 1e-3)
        assert_allclose(dd[5:-5], acc[5:-5], atol=2e-2 * np.abs(acc).max())
    assert h.t_s.size == 5001 and h.dt_s == pytest.approx(1e-3)


def test_hull_pitch_psd_peaks_near_the_suspension_mode():
    h = hull_motion("E", 30, 200.0, 0.01, seed=4)
    f, p = welch(h.pitch_rate_rad_s, fs=100.0, nperseg=4096)
    assert 0.6 < f[np.argmax(p)] < 1.3


def test_standing_still_is_still():
    h = hull_motion("E", 0.0, 2.0, 0.01, seed=1)
    assert np.all(h.pitch_rad == 0) and h.t_s.size == 201
