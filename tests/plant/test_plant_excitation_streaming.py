"""A replay reads what its run needs: the file streamed line by line, stopped past the
run's end, the same motion as from the whole file, and memory that does not follow the
file's length (issue 26, item 1). The 38 refusals of the whole-file reader are in
test_plant_excitation*.py and hold unchanged."""

from __future__ import annotations

import gzip
import math
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from plant.excitation import ExcitationError, HullMotion, read_hull_motion, write_hull_motion_csv
from plant.excitation_csv import MARGIN_S
from plant.plant import HullSampler, interp_index


def _sine_motion(duration_s: float, rate_hz: float) -> HullMotion:
    """Consistent angle, rate and acceleration (derivatives by hand), a_z of zero mean."""
    t = np.arange(int(round(duration_s * rate_hz)) + 1) / rate_hz
    w_p, w_y, w_z = 2 * math.pi * 0.7, 2 * math.pi * 0.3, 2 * math.pi * 1.9
    return HullMotion(t, 0.02 * np.sin(w_y * t), 0.02 * w_y * np.cos(w_y * t),
                      -0.02 * w_y**2 * np.sin(w_y * t), 0.01 * np.sin(w_p * t) + 0.004,
                      0.01 * w_p * np.cos(w_p * t), -0.01 * w_p**2 * np.sin(w_p * t),
                      0.8 * np.sin(w_z * t))


def _file(tmp_path: Path, duration_s: float, rate_hz: float = 200.0,
          name: str = "hull.csv") -> Path:
    p = tmp_path / name
    write_hull_motion_csv(_sine_motion(duration_s, rate_hz), p)
    return p


def test_a_run_reads_only_up_to_its_end_and_gets_the_whole_files_motion(tmp_path):
    p = _file(tmp_path, 60.0)
    whole = read_hull_motion(p, 1e-3)
    part = read_hull_motion(p, 1e-3, until_s=5.0)
    assert whole.source["whole_file"] and whole.source["file_duration_s"] == pytest.approx(60)
    assert not part.source["whole_file"] and part.source["file_duration_s"] is None
    # the rows up to 5 s + the margin, and the first one past it
    assert part.source["rows"] == int(round((5.0 + MARGIN_S) * 200)) + 2
    assert part.source["read_to_s"] == pytest.approx(5.0 + MARGIN_S + 0.005)
    n = part.motion.t_s.size - 2  # all but the last samples: the same neighbours
    for name in ("t_s", "pitch_rad", "pitch_rate_rad_s", "pitch_acc_rad_s2", "yaw_rad",
                 "accel_z_m_s2"):
        assert_array_equal(getattr(part.motion, name)[:n], getattr(whole.motion, name)[:n])


def test_derived_columns_are_those_of_the_whole_file_within_the_run(tmp_path):
    """Angles only: the rates and accelerations are derivatives; rates only: the angle an
    integral from the first sample. Within the run they do not depend on where reading
    stopped."""
    m = _sine_motion(30.0, 200.0)
    for cols in (("t_s", "pitch_rad"), ("t_s", "pitch_rate_rad_s", "yaw_rate_rad_s")):
        p = tmp_path / f"{len(cols)}.csv"
        lines = [",".join(cols)] + [",".join(f"{getattr(m, c)[i]:.9e}" for c in cols)
                                    for i in range(m.t_s.size)]
        p.write_text("\n".join(lines) + "\n")
        whole = read_hull_motion(p, 1e-3).motion
        part = read_hull_motion(p, 1e-3, until_s=4.0).motion
        k = int(4.0 / 1e-3) + 1
        for name in ("pitch_rad", "pitch_rate_rad_s", "pitch_acc_rad_s2", "yaw_rad"):
            assert_allclose(getattr(part, name)[:k], getattr(whole, name)[:k], rtol=0,
                            atol=1e-15)


def test_the_checks_hold_for_the_rows_read(tmp_path):
    """Degrees at 30 s: a 5 s run does not read them (docs/excitation.md says so); a
    20 s run does not either; a 40 s run, and a run of the whole file, are refused."""
    m = _sine_motion(60.0, 200.0)
    pitch = m.pitch_rad.copy()
    pitch[6000:] = np.degrees(pitch[6000:])  # from t = 30 s
    p = tmp_path / "late_degrees.csv"
    write_hull_motion_csv(HullMotion(m.t_s, m.yaw_rad, m.yaw_rate_rad_s, m.yaw_acc_rad_s2,
                                     pitch, m.pitch_rate_rad_s, m.pitch_acc_rad_s2,
                                     m.accel_z_m_s2), p)
    for until in (5.0, 20.0):
        assert not read_hull_motion(p, 1e-3, until_s=until).source["whole_file"]
    for until in (40.0, None):
        with pytest.raises(ExcitationError,
                           match=r"column 'pitch_rad' must be in \[-0\.6, 0\.6\] rad .*degrees\?"):
            read_hull_motion(p, 1e-3, until_s=until)


@pytest.mark.parametrize("ending", ["\r\n", "\r"])
def test_other_line_endings_are_read_and_numbered_as_before(tmp_path, ending):
    p = tmp_path / "crlf.csv"
    p.write_bytes(ending.join(["# c", "t_s,pitch_rad", "0,0", "0.1,abc", ""]).encode())
    with pytest.raises(ExcitationError) as e:
        read_hull_motion(p, 1e-3)
    assert str(e.value).startswith(f"{p}:4: not a number in column 'pitch_rad'")
    good = tmp_path / "good.csv"
    m = _sine_motion(2.0, 200.0)
    write_hull_motion_csv(m, good)
    good.write_bytes(good.read_bytes().replace(b"\n", ending.encode()))
    assert_allclose(read_hull_motion(good, 1e-3).motion.pitch_rad[::5], m.pitch_rad,
                    atol=1e-8)


def test_a_byte_that_is_not_utf8_is_named_with_its_offset(tmp_path):
    data = b"t_s,pitch_rad\n0,0\n0.1,0\n0.2,\xff\n"
    p = tmp_path / "latin.csv"
    p.write_bytes(data)
    with pytest.raises(ExcitationError) as e:
        read_hull_motion(p, 1e-3)
    msg = str(e.value)
    assert "\n" not in msg
    at = data.index(b"\xff")
    assert f"not UTF-8 text (byte 0xff at offset {at})" in msg


def test_a_damaged_gzip_is_one_line(tmp_path):
    src = _file(tmp_path, 20.0)
    z = gzip.compress(src.read_bytes())
    p = tmp_path / "cut.csv.gz"
    p.write_bytes(z[: len(z) // 2])  # cut mid-stream
    with pytest.raises(ExcitationError, match=r"gzip data is damaged") as e:
        read_hull_motion(p, 1e-3)
    assert "\n" not in str(e.value)
    ok = tmp_path / "ok.csv.gz"
    ok.write_bytes(z)
    got = read_hull_motion(ok, 1e-3, until_s=3.0)
    assert got.source["gzip"] and not got.source["whole_file"]


def test_the_sampler_interpolates_every_sample_across_its_cache_windows():
    m = _sine_motion(30.0, 1000.0)  # 30 001 samples: several CHUNKs
    s = HullSampler(m)
    cols = (m.yaw_rad, m.yaw_rate_rad_s, m.yaw_acc_rad_s2, m.pitch_rad, m.pitch_rate_rad_s,
            m.pitch_acc_rad_s2, m.accel_z_m_s2)
    rng = np.random.default_rng(3)
    times = np.concatenate((np.arange(0, 30.2, 0.0007), rng.uniform(-1, 31, 500)))
    lists = [c.tolist() for c in cols]  # the sampler before: whole columns as lists
    for t in times:  # forwards, then anywhere (back to the start, past the end)
        got = s.at(float(t))
        assert_allclose(got, [np.interp(t, m.t_s, c) for c in cols], rtol=0, atol=1e-12)
        i, f = interp_index(float(t), 0.0, 1000.0, m.t_s.size - 1)
        assert got == tuple(c[i] + f * (c[i + 1] - c[i]) for c in lists)  # bit for bit


def test_the_sampler_interpolates_across_its_cache_window_edges():
    """The fast tier's smaller sibling of the test above: every sample near each edge of
    the sampler's cache windows (and a jump back), bit for bit as the whole-list sampler."""
    m = _sine_motion(10.0, 1000.0)  # 10 001 samples: three cache windows
    s = HullSampler(m)
    cols = (m.yaw_rad, m.yaw_rate_rad_s, m.yaw_acc_rad_s2, m.pitch_rad, m.pitch_rate_rad_s,
            m.pitch_acc_rad_s2, m.accel_z_m_s2)
    lists = [c.tolist() for c in cols]
    edges = [HullSampler.CHUNK * j / 1000.0 for j in (1, 2)]
    times = np.concatenate([np.arange(e - 0.01, e + 0.01, 0.0003) for e in edges] + [[0.5]])
    for t in times:
        got = s.at(float(t))
        i, f = interp_index(float(t), 0.0, 1000.0, m.t_s.size - 1)
        assert got == tuple(c[i] + f * (c[i + 1] - c[i]) for c in lists)
