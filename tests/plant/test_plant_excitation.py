"""Hull-motion CSV: schema, conversions, and one clear error per kind of bad file."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

from plant import BENCH, Plant
from plant.excitation import ExcitationError, HullMotion, load_hull_motion_csv
from plant.road import generate_road_csv, hull_motion

SHIPPED = Path(__file__).resolve().parents[2] / "configs" / "excitation" / "road_E_30kmh.csv"


def _write(tmp_path, text, name="hull.csv"):
    p = tmp_path / name
    p.write_text(text)
    return p


@pytest.mark.parametrize("text, line, problem", [
    ("", None, "empty file"),
    ("# only a comment\n", None, "empty file"),
    ("t_s,pitch_rad\n", 1, "no data rows"),
    ("t_s,yaw_rad\n0,0\n1,0\n", 1, "missing column: pitch_rad or pitch_rate_rad_s"),
    ("pitch_rad\n0\n", 1, "missing column: t_s"),
    ("t_s,pitch_deg\n0,0\n", 1, "wrong unit: pitch in deg, expected rad"),
    ("t_s,pitch_rate_deg_s\n0,0\n", 1, "wrong unit: pitch_rate in deg_s, expected rad_s"),
    ("t_ms,pitch_rad\n0,0\n", 1, "wrong unit: t in ms, expected s"),
    ("t_s,roll_rad\n0,0\n", 1, "missing column: pitch_rad or pitch_rate_rad_s (columns found: "
                               "t_s, roll_rad"),
    ("t_s,pitch_rad,pitch_rad\n0,0,0\n", 1, "duplicate column"),
    ("t_s,pitch_rad\n0,0\n0.1,abc\n", 3, "not a number in column 'pitch_rad'"),
    ("t_s,pitch_rad\n0,0\n0.1,nan\n", 3, "must be finite"),
    ("t_s,pitch_rad\n0,0\n0.1,inf\n", 3, "must be finite"),
    ("t_s,pitch_rad\n0,0\n0.1,0\n0.1,0\n", 4, "time not increasing"),
    ("t_s,pitch_rad\n0,0\n0.2,0\n0.1,0\n", 4, "time not increasing"),
    ("t_s,pitch_rad\n0,0\n0.1\n", 3, "1 fields, expected 2"),
])
def test_each_bad_file_names_file_line_and_problem(tmp_path, text, line, problem):
    p = _write(tmp_path, text)
    with pytest.raises(ExcitationError) as e:
        load_hull_motion_csv(p, dt_s=1e-3)
    msg = str(e.value)
    assert "\n" not in msg
    assert msg.startswith(f"{p}:{line}: " if line else f"{p}: ")
    assert problem in msg


def test_missing_file_is_an_excitation_error(tmp_path):
    with pytest.raises(ExcitationError, match="cannot read"):
        load_hull_motion_csv(tmp_path / "nope.csv", dt_s=1e-3)


def test_angles_only_are_differentiated_and_resampled(tmp_path):
    t = np.arange(0, 2.0001, 0.01)
    w = 2 * math.pi * 0.5
    rows = "\n".join(f"{ti:.4f},{0.01 * math.sin(w * ti):.9e}" for ti in t)
    p = _write(tmp_path, "# comment\nt_s,pitch_rad\n" + rows + "\n")
    h = load_hull_motion_csv(p, dt_s=1e-3, scale=0.5)
    assert h.t_s.size == 2001 and h.dt_s == pytest.approx(1e-3)
    tt = h.t_s
    assert_allclose(h.pitch_rad, 0.005 * np.sin(w * tt), atol=2e-6)
    inner = slice(20, -20)
    assert_allclose(h.pitch_rate_rad_s[inner], 0.005 * w * np.cos(w * tt[inner]), atol=2e-5)
    assert np.all(h.yaw_rad == 0) and np.all(h.accel_z_m_s2 == 0)


def test_rates_only_are_integrated_from_zero(tmp_path):
    t = np.arange(0, 1.0001, 0.002)
    rows = "\n".join(f"{ti:.4f},{math.cos(3 * ti):.9e},0.1" for ti in t)
    p = _write(tmp_path, "t_s,pitch_rate_rad_s,yaw_rate_rad_s\n" + rows + "\n")
    h = load_hull_motion_csv(p, dt_s=1e-3)
    assert_allclose(h.pitch_rad, np.sin(3 * h.t_s) / 3, atol=1e-5)
    assert_allclose(h.yaw_rad, 0.1 * h.t_s, atol=1e-9)
    assert_allclose(h.pitch_acc_rad_s2[5:-5], -3 * np.sin(3 * h.t_s[5:-5]), atol=1e-3)


def test_shipped_road_file_loads_and_matches_its_generator(tmp_path):
    h = load_hull_motion_csv(SHIPPED, dt_s=1e-3)
    assert h.t_s[0] == 0.0 and h.duration_s == pytest.approx(10.0)
    ref = hull_motion("E", 30.0, 10.0, 0.005, seed=1)
    assert_allclose(h.pitch_rate_rad_s[::5], ref.pitch_rate_rad_s, rtol=1e-5, atol=1e-9)
    assert 3.0 < math.degrees(np.sqrt(np.mean(h.pitch_rate_rad_s**2))) < 5.5
    # regenerating gives the same file content (to the printed digits)
    again = tmp_path / "again.csv"
    generate_road_csv(again, "E", 30.0, 10.0, 0.005, 1)
    a = load_hull_motion_csv(again, dt_s=1e-3)
    assert_allclose(a.pitch_rad, h.pitch_rad, rtol=1e-5, atol=1e-12)
    # and drives a plant
    plant = Plant(BENCH, excitation=h)
    for _ in range(100):
        plant.step(0.0, 0.0)
    assert plant.truth().hull_pitch_rad == pytest.approx(h.pitch_rad[100])


def test_hull_motion_zeros_and_validation():
    z = HullMotion.zeros(1.0, 0.01)
    assert z.t_s.size == 101 and not z.pitch_rad.any()
    with pytest.raises(ValueError, match="samples"):
        HullMotion(np.zeros(3), *([np.zeros(3)] * 6), np.zeros(2))
