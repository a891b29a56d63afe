"""What a kill cannot take: rows in the OS's hands every 0.2 s of run, in whole rows; the
running summary.json written at the start and refreshed every 0.5 s of run, in the slack
only; recovery of torn files and its refusals (issue 26 item 2). In-process, fake time."""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys

import numpy as np
import pytest

from hil.config import scenarios
from hil.config.preset import load_preset
from hil.loop.plant_side import PlantSide
from hil.record.formats.spool import ROW_BYTES, spool_path
from hil.record.rows import COLUMNS, DURABLE_EVERY_S
from hil.record.signals_file import count_rows, read_signals, signal_writer
from hil.run import progress, sim
from hil.run.recover import recover_run
from hil.testing.faketime import run_fake
from tests.hil.test_signal_formats import FORMATS as TABLE

FORMATS = [pytest.param(f"signals{p.values[0].suffix}", id=p.id, marks=p.marks) for p in TABLE]

HIL = [sys.executable, "-m", "hil"]


def _row(k: int, dt_s: float) -> tuple[float, ...]:
    return (k * dt_s, float(k), *[0.001 * k] * (len(COLUMNS) - 2))


def _rows_on_disk(path) -> int:
    """Rows another process would find now (what a kill leaves), whole rows checked."""
    spool = spool_path(path)
    if spool.exists():
        size = os.path.getsize(spool)
        assert size % ROW_BYTES == 0, f"a torn row in the spool: {size} bytes"
        return size // ROW_BYTES
    with open(path, "rb") as fh:
        return max(0, fh.read().count(b"\n") - 1)


@pytest.mark.parametrize("rate_hz", [1000.0, 200.0])
@pytest.mark.parametrize("name", FORMATS)
def test_rows_reach_the_os_every_0_2_s_of_run_in_whole_rows(tmp_path, name, rate_hz):
    dt_s, batch = 1.0 / rate_hz, 7
    writer = signal_writer(tmp_path / name)
    worst = 0
    for k in range(int(3 * rate_hz)):
        writer.append(_row(k, dt_s))
        if writer.pending == batch:
            writer.flush()
            worst = max(worst, writer.rows_written - _rows_on_disk(tmp_path / name))
    # at most DURABLE_EVERY_S of run (and the batch that crossed it) not yet on disk
    assert worst <= round(DURABLE_EVERY_S * rate_hz) + batch, worst
    writer.close()
    assert count_rows(tmp_path / name) == int(3 * rate_hz)


def _step(duration_s: float):
    p = load_preset("bench")
    return p, scenarios.build(scenarios.ScenarioSpec("step", duration_s=duration_s), p.dt_s)


def _spy_refresh(monkeypatch, out):
    """(ticks, rows written, summary.json as then on disk) of every refresh; the bridge's
    are written by a thread, so there the file is what the writer had written by then."""
    seen = []
    original = progress.RunningSummary.refresh

    def spy(self, ticks, rows_written):
        original(self, ticks, rows_written)
        s = json.loads((out / "summary.json").read_text())
        seen.append((ticks, rows_written, s))

    monkeypatch.setattr(progress.RunningSummary, "refresh", spy)
    return seen


def _spy_writes(monkeypatch):
    """The texts the summary writer puts on disk, parsed (from whichever thread)."""
    written = []
    original = progress.write_text_atomic

    def spy(path, text):
        original(path, text)
        written.append(json.loads(text))

    monkeypatch.setattr(progress, "write_text_atomic", spy)
    return written


def test_hil_sim_writes_a_running_summary_first_and_every_half_second(tmp_path, monkeypatch):
    out = tmp_path / "run"
    seen = _spy_refresh(monkeypatch, out)
    p, sc = _step(3.0)
    res = sim.run_offline(p, sc, "smc_rbf", out, keep_signals=False)
    ticks = [t for t, _, _ in seen]
    assert ticks[0] == 0 and seen[0][2]["running"]["rows_written"] == 0  # before tick 0
    assert np.all(np.diff(ticks) == round(0.5 / p.dt_s)), ticks
    for t, rows, s in seen:
        assert s["ended"] == "running" and s["running"]["ticks"] == t
        assert rows == t  # every row made is written before the refresh says so
        assert s["preset"] == "bench" and s["controller"] == "smc_rbf"
        assert s["signals_file"] == "signals.csv" and s["ticks_planned"] == 3000
    final = json.loads((out / "summary.json").read_text())
    assert final["ended"] == "completed" == res.summary["ended"]


def test_the_bridge_refreshes_in_the_slack_every_half_second(tmp_path, monkeypatch):
    calls = []
    original = PlantSide._refresh_now

    def spy(self):
        margin = getattr(self, "_deadline", 0.0) - self.clock.now()
        calls.append((self.k, margin, self.cmd is not None and self.cmd.tick_echo == self.k))
        original(self)

    monkeypatch.setattr(PlantSide, "_refresh_now", spy)
    seen = _spy_refresh(monkeypatch, tmp_path)
    written = _spy_writes(monkeypatch)
    p, sc = _step(3.0)
    summary, _ = run_fake(p, sc, tmp_path)
    assert summary["ended"] == "completed"
    assert json.loads((tmp_path / "summary.json").read_text())["ended"] == "completed"
    assert seen[0][0] == 0 and seen[0][2]["ended"] == "running"  # on disk before tick 0
    # the writer thread wrote running summaries only, the newest it was offered each time
    ticks_written = [w["running"]["ticks"] for w in written]
    assert ticks_written == sorted(set(ticks_written)) and ticks_written[0] == 0
    assert set(ticks_written) <= {t for t, _, _ in seen} and len(ticks_written) >= 2
    assert all(w["ended"] == "running" and w["preset"] == "bench" for w in written)
    period = p.dt_s
    ks = [k for k, _, _ in calls]
    assert len(ks) >= 4 and all(500 <= g <= 1000 for g in np.diff([0, *ks])), ks
    for _, margin, answered in calls:  # never in a tick's work: with half a period to spare
        assert margin > 0.5 * period and answered
    for ticks, rows, s in seen[1:]:
        assert s["mode"] == "realtime" and rows <= ticks and s["running"]["ticks"] <= ticks


def test_the_lockstep_bridge_refreshes_too(tmp_path, monkeypatch):
    seen = _spy_refresh(monkeypatch, tmp_path)
    p, sc = _step(2.0)
    summary, _ = run_fake(p, sc, tmp_path, mode="lockstep")
    assert json.loads((tmp_path / "summary.json").read_text())["ended"] == "completed"
    assert summary["ended"] == "completed"
    assert [t for t, _, _ in seen] == [0, 500, 1000, 1500, 2000]
    assert all(rows == ticks for ticks, rows, _ in seen)  # the rows written first


def _running_dir(tmp_path, name, write):
    """A run directory as a killed process leaves it: the running summary, ``write``'s
    signals."""
    p, sc = _step(10.0)
    out = tmp_path / "run"
    out.mkdir()
    progress.running_summary(p, sc, out, mode="offline", labels={"controller": "pid"},
                             signals_name=name)
    write(out / name)
    return out


def test_a_torn_spool_loses_only_its_partial_last_row(tmp_path):
    pytest.importorskip("pyarrow")
    data = np.array([_row(k, 1e-3) for k in range(1234)])

    def write(path):
        with open(spool_path(path), "wb") as fh:
            fh.write(data.tobytes())
            fh.write(b"\x01" * 50)  # the kill tore this write

    out = _running_dir(tmp_path, "signals.parquet", write)
    s = recover_run(out, json.loads((out / "summary.json").read_text()))
    back = read_signals(out / "signals.parquet")
    np.testing.assert_array_equal(back["tick"], np.arange(1234))
    np.testing.assert_array_equal(back["err_el_rad"], data[:, COLUMNS.index("err_el_rad")])
    assert s["killed"]["rows"] == 1234 and "torn last row of 50 bytes" in s["killed"]["signals"]
    assert s["killed"]["last_row_t_s"] == pytest.approx(1.233)
    assert s["cut_off"]["at_s"] == pytest.approx(1.234) and not s["cut_off"]["window_complete"]


def test_a_torn_csv_line_is_cut(tmp_path):
    def write(path):
        w = signal_writer(path)
        for k in range(300):
            w.append(_row(k, 1e-3))
        w.close()
        with open(path, "a") as fh:
            fh.write("0.3,300,0.1")  # the kill tore this line

    out = _running_dir(tmp_path, "signals.csv", write)
    s = recover_run(out, json.loads((out / "summary.json").read_text()))
    assert count_rows(out / "signals.csv") == 300 == s["ticks"]
    assert (out / "signals.csv").read_bytes().endswith(b"\n")
    assert s["ended"] == "killed" and s["exit_code"] == 137
    assert "torn last line of 11 bytes cut" in s["killed"]["signals"]


def test_recover_refuses_a_run_whose_process_is_alive(tmp_path):
    out = _running_dir(tmp_path, "signals.csv", lambda path: signal_writer(path).close())
    live = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        s = json.loads((out / "summary.json").read_text())
        s["running"].update(pid=live.pid, host=socket.gethostname())
        (out / "summary.json").write_text(json.dumps(s))
        for cmd in ("recover", "report"):
            proc = subprocess.run([*HIL, cmd, str(out)], capture_output=True, text=True)
            assert proc.returncode == 2, proc.stderr
            lines = proc.stderr.strip().splitlines()
            assert len(lines) == 1 and f"still going (pid {live.pid}" in lines[0], lines
        assert json.loads((out / "summary.json").read_text())["ended"] == "running"
    finally:
        live.kill()
        live.wait()


def test_recover_outside_a_run_directory_is_one_line(tmp_path):
    proc = subprocess.run([*HIL, "recover", str(tmp_path)], capture_output=True, text=True)
    assert proc.returncode == 2
    assert proc.stderr.strip() == f"hil: error: {tmp_path}: not a run directory (no summary.json)"


def test_hil_sim_ending_on_an_exception_leaves_no_running_summary(tmp_path, monkeypatch):
    from hil.controllers import ControllerError
    from hil.loop.closed_loop import ClosedLoop

    tick = ClosedLoop.tick

    def failing(self, k):
        if k == 1234:
            raise ControllerError("non-finite torque (nan, 0.0) at t = 1.234 s")
        return tick(self, k)

    monkeypatch.setattr(ClosedLoop, "tick", failing)
    p, sc = _step(3.0)
    with pytest.raises(ControllerError):
        sim.run_offline(p, sc, "pid", tmp_path, keep_signals=False)
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["ended"] == "fault" and s["exit_code"] == 1 and "running" not in s
    assert s["cause"] == {"kind": "crash", "t_s": pytest.approx(1.234),
                          "detail": "ControllerError: non-finite torque (nan, 0.0) at t = 1.234 s"}
    assert s["ticks"] == 1234 == count_rows(tmp_path / "signals.csv")
    assert s["metrics"]["az"]["peak_torque_nm"] is not None


def test_a_torn_traffic_log_line_is_cut_so_canplayer_reads_the_rest(tmp_path):
    torn = "(1797780000.001000) can0 10"

    def write(path):
        signal_writer(path).close()
        (path.parent / "traffic.log").write_text(
            "(1797780000.000000) can0 101#0011223344556677\n" + torn)

    out = _running_dir(tmp_path, "signals.csv", write)
    s = json.loads((out / "summary.json").read_text())
    s["traffic_file"] = "traffic.log"
    s = recover_run(out, s)
    assert (out / "traffic.log").read_text() == "(1797780000.000000) can0 101#0011223344556677\n"
    assert s["killed"]["traffic"] == f"traffic.log: a torn last line of {len(torn)} bytes cut"
