"""The live status (hil.live): drawn in place on a terminal, a plain line per 10 % in a
log, nothing with --quiet; taken in the loop's slack only, and never changing the run."""

from __future__ import annotations

import json
import os
import pty
import re
import select
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from hil.live import snapshot
from hil.live.status import LiveStatus
from hil.live.text import plain_line, safe_text
from hil.loop.plant_side import STATUS_EVERY_S, STATUS_MARGIN_S
from tests.hil.fakes import run_fake_loop

# 100 Hz leaves a wide slack on a loaded machine; the watchdog must cover 2 ticks
LOOP = ["loop", "--duration-s", "2", "--rate-hz", "100", "--watchdog-ms", "50"]
PLAIN = re.compile(r"^plant +(\d+) %: ", re.M)
RENDER = re.compile(rb"(\d+) %  ([\d.]+) of 2 s, (\d+) ticks")


def _hil(args: list[str], out: Path, *, tty: bool) -> tuple[bytes, int]:
    """``python -m hil ARGS --out OUT``, stdout on a pty's slave (tty) or a pipe."""
    env = {k: v for k, v in os.environ.items() if k != "HIL_STATUS"}
    argv = [sys.executable, "-m", "hil", *args, "--out", str(out)]
    if not tty:
        p = subprocess.run(argv, capture_output=True, env=env, timeout=120)
        return p.stdout, p.returncode
    master, slave = pty.openpty()
    proc = subprocess.Popen(argv, stdout=slave, stderr=subprocess.DEVNULL,
                            stdin=subprocess.DEVNULL, env=env)
    os.close(slave)
    buf = b""
    try:
        while True:
            ready, _, _ = select.select([master], [], [], 1.0)
            if ready:
                try:
                    data = os.read(master, 65536)
                except OSError:  # EIO: every writer of the slave has closed it
                    break
                if not data:
                    break
                buf += data
            elif proc.poll() is not None:
                break
        rc = proc.wait(timeout=120)
    finally:
        os.close(master)
    return buf, rc


@pytest.mark.slow
def test_terminal_status_is_redrawn_in_place(tmp_path: Path) -> None:
    out, rc = _hil(LOOP, tmp_path / "run", tty=True)
    assert rc == 0, out[-2000:]
    renders = RENDER.findall(out)
    ticks = [int(t) for _, _, t in renders]
    assert len(set(ticks)) >= 3, out[:2000]  # several distinct states drawn
    assert ticks == sorted(ticks) and ticks[-1] == 200  # in order, the last one complete
    assert b"\x1b[1A" in out or b"\r" in out  # redrawn over itself (cursor up / return)
    assert b"commands on time" in out and b"torque applied" in out
    assert b"ended=completed" in out  # the summary follows the status
    assert not PLAIN.search(out.decode(errors="replace"))  # no log lines on a terminal


@pytest.mark.slow
def test_log_gets_a_plain_line_per_tenth(tmp_path: Path) -> None:
    out, rc = _hil(LOOP, tmp_path / "run", tty=False)
    text = out.decode()
    assert rc == 0, text
    pct = [int(p) for p in PLAIN.findall(text)]
    assert len(pct) == 10 and pct == sorted(pct) and pct[-1] == 100, text
    # each line is of its own tenth: the nth at least n*10 %, below (n+1)*10 %
    assert all(10 * (i + 1) <= p < 10 * (i + 2) for i, p in enumerate(pct)), pct
    assert "\x1b[" not in text and "\r" not in text  # no terminal codes in a log
    assert text.index("ended=completed") > text.rindex("plant 100 %")


@pytest.mark.slow
@pytest.mark.parametrize("tty", [True, False])
def test_quiet_prints_no_status(tmp_path: Path, tty: bool) -> None:
    out, rc = _hil([*LOOP, "--quiet"], tmp_path / "run", tty=tty)
    assert rc == 0
    assert b"ended=completed" in out
    assert not RENDER.search(out) and not PLAIN.search(out.decode(errors="replace"))
    assert b"\x1b[1A" not in out


def test_sim_prints_a_line_per_tenth_of_its_ticks(tmp_path: Path) -> None:
    out, rc = _hil(["sim", "--duration-s", "1"], tmp_path / "sim", tty=False)
    lines = [ln for ln in out.decode().splitlines() if ln.startswith("sim ")]
    assert rc == 0
    assert [ln.split(": ")[1].split(";")[0] for ln in lines] == [
        f"{100 * i} of 1000 ticks" for i in range(1, 11)]


def test_status_is_taken_in_the_slack_and_changes_nothing(tmp_path: Path) -> None:
    """Fake time: every call of the hook has more than the margin left before the
    deadline, the calls are spaced by STATUS_EVERY_S or fall on a new tenth, and the run's
    figures and signals equal those of the same run without the status."""
    calls: list[dict[str, Any]] = []

    def hook(side: Any, metrics: Any) -> None:
        now = side.clock.now()
        calls.append({"now": now, "left": side._deadline - now,  # noqa: SLF001 - the test
                      "snap": snapshot.plant(side, metrics, 1.0)})

    with_status, _ = run_fake_loop(tmp_path / "a", duration_s=1.0, status_line=hook)
    without, _ = run_fake_loop(tmp_path / "b", duration_s=1.0)
    margin = max(0.3 * 1e-3, STATUS_MARGIN_S)
    in_loop = calls[:-1]  # the last call is after the run (all rows written)
    assert len(in_loop) >= 10
    assert all(c["left"] > margin for c in in_loop)
    for a, b in zip(in_loop, in_loop[1:], strict=False):
        new_tenth = b["snap"]["ticks"] // 100 > a["snap"]["ticks"] // 100
        assert b["now"] - a["now"] >= STATUS_EVERY_S - 1e-9 or new_tenth
    assert calls[-1]["snap"]["ticks"] == 1000
    assert with_status["metrics"] == without["metrics"]
    assert (tmp_path / "a" / "signals.csv").read_bytes() == (
        tmp_path / "b" / "signals.csv").read_bytes()


def test_status_shows_the_safe_state_and_mu_theta(tmp_path: Path) -> None:
    """A DSP killed mid-run: the status says which trip, since when, zero torque; the last
    snapshot's mu_theta is the summary's."""
    from hil.config.faults import parse_faults

    snaps: list[dict[str, Any]] = []
    summary, _ = run_fake_loop(
        tmp_path / "r", duration_s=2.0, faults=parse_faults("dsp_kill_at_s=1.5"),
        status_line=lambda side, m: snaps.append(snapshot.plant(side, m, 2.0, (1.2, 2.0))))
    before = [s for s in snaps if s["t_s"] < 1.5]
    assert before and not any(s["safe"] for s in before)
    last = snaps[-1]
    assert last["safe"] and last["fault"] == "watchdog"
    words = safe_text(last)
    assert "SAFE STATE" in words and "zero torque" in words
    assert f"since {last['safe_since_s']:.3f} s" in words
    first = summary["loop"]["safe_states"][0]
    assert abs(last["safe_since_s"] - first["t_s"]) < 1e-9
    for i, axis in enumerate(("az", "el")):
        assert last["mu_theta_mrad"][i] == pytest.approx(
            summary["metrics"][axis]["mean_abs_error_rad"] * 1e3, rel=1e-12)
    assert "SAFE STATE" in plain_line(last)


def _snap(ticks: int, n: int = 1000) -> dict[str, Any]:
    return {"kind": "sim", "t_s": ticks * 1e-3, "total_s": n * 1e-3, "ticks": ticks,
            "ticks_total": n, "mu_theta_mrad": None}


def test_plain_mode_cut_off_run_ends_with_its_last_state(tmp_path: Path) -> None:
    path = tmp_path / "log.txt"
    with path.open("w") as f:
        status = LiveStatus("plain", f)
        for k in range(0, 460, 7):
            status.show(_snap(k))
        status.close()
    lines = path.read_text().splitlines()
    assert [ln.split(": ")[1] for ln in lines] == [
        f"{k} of 1000 ticks" for k in (105, 203, 301, 406, 455)]


def test_terminal_mode_never_blocks_on_a_stalled_viewer(tmp_path: Path,
                                                        monkeypatch: pytest.MonkeyPatch) -> None:
    """A viewer that reads nothing: the pipe fills, snapshots are dropped and counted,
    show() returns every time; closing still ends the viewer."""
    monkeypatch.setenv("HIL_STATUS", "tty")
    with (tmp_path / "screen").open("w") as screen:
        status = LiveStatus("tty", screen)
        assert status._viewer is not None  # noqa: SLF001 - the test stalls it
        os.kill(status._viewer.pid, 19)  # SIGSTOP  # noqa: SLF001
        big = {**_snap(1), "pad": "x" * 3000}
        for _ in range(200):  # 600 kB through a 64 kB pipe
            status.show(big)
        assert status.dropped > 0 and status.shown == 200
        os.kill(status._viewer.pid, 18)  # SIGCONT  # noqa: SLF001
        status.close()
    assert (tmp_path / "screen").stat().st_size > 0  # it drew what it got


def test_snapshot_is_json_and_small(tmp_path: Path) -> None:
    snaps: list[dict[str, Any]] = []
    run_fake_loop(tmp_path / "r", duration_s=0.3,
                  status_line=lambda side, m: snaps.append(snapshot.plant(side, m, 0.3)))
    assert len(json.dumps(snaps[-1])) < 4096  # one atomic pipe write (PIPE_BUF)


def test_dsp_status_is_the_dsp_sides_and_spaced_by_its_clock() -> None:
    """hil dsp: the hook sees what the DSP answered and rejected, every STATUS_EVERY_S of
    its (fake) clock, never more often."""
    from hil.config import scenarios
    from hil.config.preset import load_preset
    from hil.loop.clock import FakeClock
    from hil.loop.dsp_side import STATUS_EVERY_S as DSP_EVERY_S
    from hil.loop.dsp_side import DspSide
    from hil.run import factory
    from tests.hil.test_dsp_polling import ScriptedBus, _measurement_pair

    preset = load_preset("bench")
    scenario = scenarios.build(scenarios.ScenarioSpec(name="step", duration_s=1.0), preset.dt_s)
    clock = FakeClock()
    bus = ScriptedBus(clock, _measurement_pair())
    dsp = DspSide(bus, factory.make_controller(preset, scenario, "pid"), preset.dt_s, clock)
    seen: list[tuple[float, dict[str, Any]]] = []
    calls = 0

    def stop() -> bool:
        nonlocal calls
        calls += 1
        return calls > 300  # 300 blocking receives of 10 ms: 3 s of fake time

    dsp.serve(stop, None, status_line=lambda d: seen.append((clock.now(), snapshot.dsp(d, 1.0))))
    bus.shutdown()
    times = [t for t, _ in seen]
    assert all(b - a >= DSP_EVERY_S - 1e-9 for a, b in zip(times, times[1:], strict=False))
    assert 3.0 / DSP_EVERY_S - 2 <= len(seen) <= 3.0 / DSP_EVERY_S + 1
    last = seen[-1][1]
    assert last["answered"] == 1 and last["ticks"] == 1 and last["rejected"] == 0
    assert "answered 1, rejected frames 0" in plain_line(last)
