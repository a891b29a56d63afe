"""Measured hull motion taken as a logger writes it, and never silently wrong.

Accepted (with a note): time not starting at 0, gzip, a UTF-8 BOM, semicolons, tabs,
decimal commas, extra columns, a rate other than the loop's. Refused with one line naming
the file, the column and the likely cause: milliseconds in t_s, degrees in a _rad column,
a scaled column, gravity in accel_z, a rate that is not its angle's derivative, gaps
(unless allowed), a run longer than the file (unless held). The broken files are in
configs/broken/ (written from the ISO model, 2 s of road E at 30 km/h, 200 Hz).
"""

from __future__ import annotations

import gzip
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

from plant.excitation import ExcitationError, covers, held, read_hull_motion
from plant.road import hull_motion

BROKEN = Path(__file__).resolve().parents[2] / "configs" / "broken"


def _clean(tmp_path, t_offset=0.0, sep=",", extra=False, name="clean.csv", decimal="."):
    h = hull_motion("E", 30.0, 2.0, 0.005, seed=1)
    cols = {"t_s": h.t_s + t_offset, "pitch_rad": h.pitch_rad,
            "pitch_rate_rad_s": h.pitch_rate_rad_s, "accel_z_m_s2": h.accel_z_m_s2}
    if extra:
        cols = {**cols, "roll_rad": h.pitch_rad * 0.3, "speed_kmh": np.full(h.t_s.size, 30.0)}
    lines = [sep.join(cols)]
    for i in range(h.t_s.size):
        lines.append(sep.join(f"{c[i]:.9g}".replace(".", decimal) for c in cols.values()))
    p = tmp_path / name
    p.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return p


def _same_motion(a, b):
    for f in ("t_s", "pitch_rad", "pitch_rate_rad_s", "accel_z_m_s2"):
        assert_allclose(getattr(a, f), getattr(b, f), rtol=1e-7, atol=1e-12)


def test_time_starting_elsewhere_is_shifted_to_zero_and_said(tmp_path):
    ref = read_hull_motion(_clean(tmp_path), 1e-3)
    got = read_hull_motion(_clean(tmp_path, t_offset=12.3, name="late.csv"), 1e-3)
    assert got.motion.t_s[0] == 0.0
    _same_motion(got.motion, ref.motion)
    assert any("time starts at 12.3 s" in n and "shifted" in n for n in got.notes)
    assert got.source["time_shift_s"] == pytest.approx(-12.3)


@pytest.mark.parametrize("how", ["gzip", "bom", "semicolon", "tab", "decimal_comma", "extra"])
def test_common_logger_files_are_read(tmp_path, how):
    ref = read_hull_motion(_clean(tmp_path), 1e-3).motion
    if how == "gzip":
        p = tmp_path / "hull.csv.gz"
        p.write_bytes(gzip.compress(_clean(tmp_path).read_bytes()))
    elif how == "bom":
        p = tmp_path / "bom.csv"
        p.write_bytes(b"\xef\xbb\xbf" + _clean(tmp_path).read_bytes())
    elif how == "semicolon":
        p = _clean(tmp_path, sep=";", name="semi.csv")
    elif how == "tab":
        p = _clean(tmp_path, sep="\t", name="tab.tsv")
    elif how == "decimal_comma":
        p = _clean(tmp_path, sep=";", decimal=",", name="comma.csv")
    else:
        p = _clean(tmp_path, extra=True, name="extra.csv")
    got = read_hull_motion(p, 1e-3)
    _same_motion(got.motion, ref)
    if how == "extra":
        assert "ignored column(s): roll_rad, speed_kmh" in got.notes
        assert got.source["ignored_columns"] == ["roll_rad", "speed_kmh"]
    if how == "decimal_comma":
        assert any("decimal commas" in n for n in got.notes)
    assert got.source["gzip"] == (how == "gzip") and got.source["bom"] == (how == "bom")


def test_resampling_to_the_loop_rate_is_named(tmp_path):
    got = read_hull_motion(_clean(tmp_path), 1e-3)
    assert got.source["file_rate_hz"] == pytest.approx(200.0)
    assert got.source["resampled_to_hz"] == pytest.approx(1000.0)
    assert "resampled from 200 to 1000 samples/s (linear)" in got.notes


@pytest.mark.parametrize("name, expected", [
    ("excitation_degrees.csv", "column 'pitch_rad' must be in [-0.6, 0.6] rad (a hull's "
                               "range), got -1.312 at t = 1.28 s: degrees?"),
    ("excitation_pitch_scaled.csv", "column 'pitch_rad' must be in [-0.6, 0.6] rad (a hull's "
                                    "range), got -228.9 at t = "),
    ("excitation_gravity.csv", "column 'accel_z_m_s2' has a mean of 9.83 m/s²: gravity "
                               "included?"),
    ("excitation_milliseconds.csv", "column 't_s' advances by 5 per sample (0.2 samples/s; "
                                    "hull motion needs >= 10/s): milliseconds in t_s?"),
    ("excitation_rate_mismatch.csv", "column 'pitch_rate_rad_s' is not the derivative of "
                                     "'pitch_rad': it has the opposite sign"),
    ("excitation_gap.csv", "gap of 1.005 s in t_s after t = 0.795 s"),
])
def test_implausible_files_are_one_line_naming_file_column_and_cause(name, expected):
    path = BROKEN / name
    with pytest.raises(ExcitationError) as e:
        read_hull_motion(path, 1e-3)
    msg = str(e.value)
    assert "\n" not in msg and msg.startswith(str(path)) and expected in msg, msg


def test_degrees_in_a_rate_column_beside_radians(tmp_path):
    h = hull_motion("D", 20.0, 4.0, 0.005, seed=2)
    lines = ["t_s,pitch_rad,pitch_rate_rad_s"] + [
        f"{t:.4f},{a:.9g},{0.1 * np.degrees(r):.9g}"  # degrees/s, and within the rate limit
        for t, a, r in zip(h.t_s, h.pitch_rad, h.pitch_rate_rad_s, strict=True)]
    p = tmp_path / "rate_deg.csv"
    p.write_text("\n".join(lines) + "\n")
    with pytest.raises(ExcitationError, match=r"is not the derivative of 'pitch_rad'.*×5\.7"):
        read_hull_motion(p, 1e-3)


def test_a_gap_is_bridged_only_when_allowed():
    got = read_hull_motion(BROKEN / "excitation_gap.csv", 1e-3, allow_gaps=True)
    assert any("1 gap(s) bridged by linear interpolation" in n for n in got.notes)
    assert got.source["gaps_bridged"] == 1


def test_a_run_longer_than_the_file_is_refused_unless_held(tmp_path):
    got = read_hull_motion(_clean(tmp_path), 1e-3)
    assert covers(got, 2.0, hold=False) is None
    with pytest.raises(ExcitationError, match=r"the file lasts 2 s, the run 5 s: .*"
                                              r"--excitation-hold"):
        covers(got, 5.0, hold=False)
    assert "holds its last attitude (rates and accelerations zero) for the last 3 s" in covers(
        got, 5.0, hold=True)
    m = held(got.motion, 5.0)
    assert m.t_s[-1] >= 5.0 and m.pitch_rad[-1] == got.motion.pitch_rad[-1]
    assert m.pitch_rate_rad_s[-1] == 0.0 and m.accel_z_m_s2[-1] == 0.0
