"""A run killed outright is a readable run (issue 26 item 2), tested by killing real
processes: ``hil sim`` and ``hil loop`` are started, SIGKILLed once well under way, then
``hil recover`` / ``hil report`` make their directory a normal run.

How far the process had got comes from a progress marker (tests/hil/killed_child.py: the
tick of every row made, written where a SIGKILL cannot take it back), never from the wall
clock: the rows recovered must reach to within 0.5 s of run of the last row computed.
"""

from __future__ import annotations

import importlib.util
import json
import math
import signal
import struct
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from hil.record.formats.spool import spool_path
from hil.record.signals_file import count_rows, read_signals

CHILD = Path(__file__).with_name("killed_child.py")
HIL = [sys.executable, "-m", "hil"]
RATE_HZ = 1000.0
LOSS_S = 0.5

needs = {
    "parquet": pytest.mark.skipif(importlib.util.find_spec("pyarrow") is None,
                                  reason="the parquet extra (pyarrow) is not installed"),
    "mf4": pytest.mark.skipif(importlib.util.find_spec("asammdf") is None,
                              reason="the mdf extra (asammdf) is not installed"),
}
# each kill is 10-20 s of processes: the csv kill of hil sim stays in the fast tier, the
# rest are marked slow (the suite's slow tier runs them)
FORMATS = [pytest.param("signals.csv", id="csv"),
           pytest.param("signals.parquet", id="parquet",
                        marks=[needs["parquet"], pytest.mark.slow]),
           pytest.param("signals.mf4", id="mf4", marks=[needs["mf4"], pytest.mark.slow])]


def _summary(out: Path) -> dict | None:
    try:
        return json.loads((out / "summary.json").read_text(encoding="utf-8"))
    except FileNotFoundError:
        return None


def _kill_when(out: Path, marker: Path, args: list[str], min_ticks: int,
               after_s: float = 0.0, timeout_s: float = 240.0) -> tuple[int, dict, list[int]]:
    """Start ``hil ARGS`` under the marker, SIGKILL it ``after_s`` after its running
    summary reports ``min_ticks`` (a refresh flushes the rows: killing at one would hide
    the loss between two); returns (last row computed, the summary left behind, ticks of
    each running summary seen)."""
    proc = subprocess.Popen([sys.executable, str(CHILD), str(marker), *args],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    seen: list[int] = []
    try:
        end = time.monotonic() + timeout_s  # a bound on a hang, not a speed asserted
        while time.monotonic() < end:
            assert proc.poll() is None, f"the run ended by itself: {proc.stderr.read()}"
            s = _summary(out)  # every read a whole JSON file: the writes are atomic
            if s is not None:
                assert s["ended"] == "running", s["ended"]
                seen.append(s["running"]["ticks"])
                if seen[-1] >= min_ticks:
                    break
            time.sleep(0.05)
        else:
            pytest.fail(f"the run did not reach {min_ticks} ticks within {timeout_s} s")
        time.sleep(after_s)
        proc.send_signal(signal.SIGKILL)
        assert proc.wait(timeout=30) == -signal.SIGKILL
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        proc.stderr.close()
    last = struct.unpack("<q", marker.read_bytes()[:8])[0]
    left = _summary(out)
    assert left is not None
    return last, left, seen


def _check_recovered(out: Path, name: str, last: int, left: dict) -> dict:
    """The directory after recovery: whole rows 0..n-1, within LOSS_S of ``last``, the
    summary saying killed and when."""
    path = out / name
    assert path.is_file() and not spool_path(path).exists()
    s = json.loads((out / "summary.json").read_text())
    assert s["ended"] == "killed" and s["exit_code"] == 137
    n = count_rows(path)
    assert n == s["killed"]["rows"] == s["ticks"] > 0
    ticks = read_signals(path, columns=["tick", "t_s"])
    np.testing.assert_array_equal(ticks["tick"], np.arange(n))  # every row, in order, once
    assert n <= last + 1, (n, last)  # nothing recovered the process had not made
    lost_s = (last + 1 - n) / RATE_HZ
    assert lost_s <= LOSS_S, f"{lost_s:.3f} s of rows lost ({last + 1} made, {n} kept)"
    assert math.isclose(s["killed"]["last_row_t_s"], ticks["t_s"][-1])
    # when: the last row's time and the last refresh's wall time, as the running summary had
    assert s["killed"]["last_refresh_at"] == left["running"]["refreshed_at"]
    assert s["running"] == left["running"]
    assert s["cut_off"]["ticks"] == n
    for key in ("preset", "scenario", "rate_hz", "duration_s", "controller", "mode"):
        assert s[key] == left[key], key
    for axis in ("az", "el"):
        assert s["metrics"][axis]["peak_torque_nm"] is not None
    return s


def _report(out: Path) -> subprocess.CompletedProcess:
    return subprocess.run([*HIL, "report", str(out)], capture_output=True, text=True,
                          timeout=300)


@pytest.mark.parametrize("name", FORMATS)
def test_a_killed_hil_sim_is_recovered_to_within_half_a_second(tmp_path, name):
    out, marker = tmp_path / "run", tmp_path / "marker"
    last, left, seen = _kill_when(out, marker, ["sim", "--duration-s", "3600", "--out",
                                                str(out), "--signals", name], 12_000,
                                   after_s=0.13)
    assert seen == sorted(seen) and left["running"]["ticks"] <= last + 1
    assert left["running"]["refresh_every_s"] == 0.5
    rec = subprocess.run([*HIL, "recover", str(out)], capture_output=True, text=True,
                         timeout=300)
    assert rec.returncode == 0, rec.stderr
    assert "KILLED" in rec.stdout and "Traceback" not in rec.stderr
    s = _check_recovered(out, name, last, left)

    # the metrics are those of a complete run of exactly the rows kept (hil sim is
    # deterministic): an independent run, not the same figures read back
    n = s["ticks"]
    ref = subprocess.run([*HIL, "sim", "--duration-s", f"{n / RATE_HZ:.3f}", "--out",
                          str(tmp_path / "ref")], capture_output=True, text=True, timeout=300)
    assert ref.returncode == 0, ref.stderr
    full = json.loads((tmp_path / "ref" / "summary.json").read_text())
    assert full["ticks"] == n
    assert s["metrics"] == full["metrics"]

    again = subprocess.run([*HIL, "recover", str(out)], capture_output=True, text=True)
    assert again.returncode == 0 and "nothing to recover (ended=killed)" in again.stdout
    rep = _report(out)
    assert rep.returncode == 0, rep.stderr
    assert "KILLED" in (out / "report.md").read_text()


@pytest.mark.slow
@pytest.mark.parametrize("name", FORMATS)
def test_a_killed_hil_loop_is_recovered_by_hil_report(tmp_path, name):
    out, marker = tmp_path / "run", tmp_path / "marker"
    last, left, _ = _kill_when(out, marker, ["loop", "--duration-s", "3600", "--quiet",
                                             "--out", str(out), "--signals", name], 1500,
                                   after_s=0.37)
    assert left["mode"] == "realtime"
    rep = _report(out)  # recovers by itself, and says so
    assert rep.returncode == 0, rep.stderr
    assert f"recovered {out}: KILLED" in rep.stdout
    assert "Traceback" not in rep.stderr
    _check_recovered(out, name, last, left)
    text = (out / "report.md").read_text()
    assert "ended: **killed** (exit code 137)" in text
    assert (out / "angles.png").is_file()
