"""Bench sessions as a user runs them: the console names every abnormal thing, every flag
does what it says or is refused in one line (exit 2), run directories never mix runs.

The runs here are short, most in fake time (hil.testing.faketime) or offline; the few
realtime ones assert on what is printed, never on timing.
"""

from __future__ import annotations

import importlib.util
import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from hil.cli.console import summary_lines
from hil.config import scenarios
from hil.config.faults import parse_faults
from hil.config.preset import load_preset
from hil.record.signals_file import read_signals
from hil.testing.faketime import run_fake

HIL = [sys.executable, "-m", "hil"]
REPO = Path(__file__).resolve().parents[2]
ROAD = REPO / "configs" / "excitation" / "road_E_30kmh.csv"


def hil(*args, timeout=300, **kw):
    return subprocess.run([*HIL, *args], capture_output=True, text=True, timeout=timeout,
                          cwd=kw.get("cwd"))


def one_line_exit_2(proc, *texts):
    assert proc.returncode == 2, (proc.returncode, proc.stderr)
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in proc.stderr, proc.stderr
    for text in texts:
        assert text in lines[0], lines[0]
    return lines[0]


def _fake(tmp_path, preset="bench", duration_s=1.0, faults="", controller="smc_rbf"):
    p = load_preset(preset)
    sc = scenarios.build(scenarios.ScenarioSpec("step", duration_s=duration_s), p.dt_s)
    summary, _ = run_fake(p, sc, tmp_path, faults=parse_faults(faults), controller=controller)
    return summary


# --------------------------------------------------------------------------- the console
def test_a_watchdog_trip_is_in_the_ended_line_with_time_and_cause(tmp_path):
    summary = _fake(tmp_path, duration_s=1.0, faults="dsp_kill_at_s=0.5")
    lines = summary_lines(summary, tmp_path)
    assert ("ended=fault (exit 1): DSP died at 0.500 s; IN SAFE STATE at 0.50" in lines[0]
            and "(watchdog)" in lines[0]), lines[0]
    assert any(x.startswith("  SAFE STATE at 0.50") and "watchdog: no valid command" in x
               and x.endswith("zero torque from then on") for x in lines), lines
    assert not any("ended=completed" in x for x in lines)


def test_hil_loop_prints_the_watchdog_trip(tmp_path):
    proc = hil("loop", "--faults", "dsp_kill_at_s=0.3", "--duration-s", "0.6", "--quiet",
               "--out", str(tmp_path / "run"), timeout=120)
    assert proc.returncode == 1, proc.stderr
    first = proc.stdout.splitlines()[0]
    assert "ended=fault (exit 1): DSP died at 0.300 s; IN SAFE STATE at" in first, proc.stdout
    assert "(watchdog)" in first, proc.stdout
    assert "SAFE STATE at" in proc.stdout


def test_clipped_commands_are_named(tmp_path, capsys):
    # the paper-literal preset's controller is the paper's network
    summary = _fake(tmp_path, preset="paper-literal", duration_s=0.3, controller="smc_rbf_paper")
    assert summary["dsp"]["clipped"] > 0
    text = "\n".join(summary_lines(summary, tmp_path))
    assert f"CLIPPED by the DSP to the wire's range: {summary['dsp']['clipped']} commands" in text
    at_limit = summary["loop"]["commands_at_wire_limit"]  # the plant's own count
    assert at_limit["el"] == summary["dsp"]["clipped"]  # gravity alone is beyond the wire
    assert f"CLIPPED: commands at the wire's torque limit in 300 ticks: el {at_limit['el']}" in text


def test_missing_commands_and_injected_drops_are_named(tmp_path):
    summary = _fake(tmp_path, duration_s=1.0, faults="drop=0.01,seed=3")
    loop = summary["loop"]
    assert loop["commands_missing"] > 0
    text = "\n".join(summary_lines(summary, tmp_path))
    assert f"{loop['commands_late']} late, {loop['commands_missing']} missing" in text
    assert f"faults injected: dropped {loop['injected']['dropped']}" in text


def test_rejections_by_reason_are_named(tmp_path):
    p = load_preset("bench")
    sc = scenarios.build(scenarios.ScenarioSpec("step", duration_s=0.3), p.dt_s)
    summary, _ = run_fake(p, sc, tmp_path, faults=parse_faults("corrupt=0.05,seed=4"))
    rejected = summary["loop"]["rejected"]
    assert rejected
    text = "\n".join(summary_lines(summary, tmp_path))
    for reason, n in rejected.items():
        assert f"{reason} {n}" in text


def test_saturation_time_is_named(tmp_path):
    summary = _fake(tmp_path, duration_s=3.0)  # the bench step saturates the elevation
    text = "\n".join(summary_lines(summary, tmp_path))
    el = summary["plant"]["saturated_s_el"]
    assert el > 0 and f"actuator saturated: az 0 s, el {el:.3g} s" in text


def test_the_gyro_drift_floor_is_named_where_it_sets_the_figures(tmp_path):
    # the DSP's drift calibration removes the nominal bias; gyro_bias=2 leaves one bias
    # uncompensated, which the estimate integrates: bias * 90 s by the end of the run
    from plant.params import BENCH

    proc = hil("sim", "--duration-s", "90", "--mismatch", "gyro_bias=2",
               "--out", str(tmp_path / "long"))
    assert proc.returncode == 0, proc.stderr
    drift_mrad = abs(BENCH.sensors.el.gyro_bias_rad_s) * 90.0 * 1e3
    assert f"el: settling n/a with a gyro drift of {drift_mrad:.3g} mrad" in proc.stdout, \
        proc.stdout
    assert "gyro bias" in proc.stdout


def test_sigint_on_hil_sim_leaves_a_complete_run_directory_marked_cut_off(tmp_path):
    out = tmp_path / "int"
    proc = subprocess.Popen([*HIL, "sim", "--duration-s", "3000", "--out", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        f = out / "signals.csv"
        if f.exists() and f.stat().st_size > 200_000:
            break
        time.sleep(0.05)
    assert proc.poll() is None
    proc.send_signal(signal.SIGINT)
    stdout, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["ended"] == "interrupted" and summary["cut_off"]["ticks"] == summary["ticks"]
    sig = read_signals(out / "signals.csv", columns=["tick"])
    assert len(sig["tick"]) == summary["ticks"] > 0
    assert "ended=interrupted" in stdout and "CUT OFF at" in stdout
    assert "the metrics are of the recorded part only" in stdout


# ------------------------------------------------------------------------- flags and paths
@pytest.mark.parametrize("args, text", [
    (["sim", "--duration-s", "inf"], "--duration-s must be a number of seconds in (0, 86400]"),
    (["sim", "--duration-s", "1e9"], "got 1e+09"),
    (["sim", "--excitation", str(ROAD)], "--excitation is for --scenario replay"),
    (["sim", "--road-class", "E"], "--road-class is for --scenario road"),
    (["loop", "--traffic", "t.xyz"], "--traffic t.xyz: python-can has no writer for '.xyz'"),
    (["loop", "--faults", "dsp_kill_at_s=-3"], "--faults dsp_kill_at_s must be >= 0, got -3.0"),
    (["sim", "--signals", "signals.xyz"], "--signals signals.xyz: unknown format"),
    (["loop", "--wait-dsp-s", "0"], "--wait-dsp-s must be a number of seconds > 0"),
    (["sim", "--scenario", "replay", "--excitation", str(ROAD), "--duration-s", "20"],
     "the file lasts 10 s, the run 20 s"),
])
def test_flags_that_cannot_do_what_they_say_are_refused(tmp_path, args, text):
    out = tmp_path / "o"
    one_line_exit_2(hil(*args, "--out", str(out)), text)
    assert not out.exists()  # nothing ran


def test_excitation_hold_runs_past_the_file_and_says_so(tmp_path):
    proc = hil("sim", "--scenario", "replay", "--excitation", str(ROAD), "--duration-s", "11",
               "--excitation-hold", "--out", str(tmp_path / "o"))
    assert proc.returncode == 0, proc.stderr
    assert "excitation: the file lasts 10 s: the hull holds its last attitude" in proc.stdout


@pytest.mark.parametrize("name", ["excitation_degrees.csv", "excitation_gravity.csv",
                                  "excitation_milliseconds.csv", "excitation_gap.csv"])
def test_a_bad_excitation_file_runs_nothing(tmp_path, name):
    out = tmp_path / "o"
    one_line_exit_2(hil("sim", "--scenario", "replay", "--excitation",
                        str(REPO / "configs" / "broken" / name), "--out", str(out)), name)
    assert not out.exists()


def test_sim_takes_rate_hz(tmp_path):
    proc = hil("sim", "--rate-hz", "500", "--duration-s", "0.5", "--out", str(tmp_path / "o"))
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert summary["rate_hz"] == 500 and summary["ticks"] == 250


def test_hil_dsp_has_no_out(tmp_path):
    proc = hil("dsp", "--out", str(tmp_path / "o"))
    assert proc.returncode == 2 and "hil dsp: --out is an option of" in proc.stderr


def test_out_path_errors_are_one_line(tmp_path):
    a_file = tmp_path / "file"
    a_file.write_text("x")
    one_line_exit_2(hil("sim", "--out", str(a_file)), "exists and is not a directory")
    one_line_exit_2(hil("sim", "--out", str(a_file / "run")), "is a file, not a directory")
    one_line_exit_2(hil("sim", "--out", "/proc/no-such/run"), "cannot write there")


def test_a_used_out_is_refused_unless_force_clears_it(tmp_path):
    out = tmp_path / "run"
    assert hil("sim", "--duration-s", "0.5", "--out", str(out)).returncode == 0
    assert hil("report", str(out)).returncode == 0
    assert (out / "report.md").exists()
    one_line_exit_2(hil("sim", "--duration-s", "0.5", "--out", str(out)), "is not empty",
                    "--force")
    # a format other than the first run's, so a leftover signals.csv would show
    signals = "signals.parquet" if importlib.util.find_spec("pyarrow") else "second.csv"
    proc = hil("sim", "--duration-s", "0.5", "--out", str(out), "--force",
               "--signals", signals)
    assert proc.returncode == 0, proc.stderr
    assert sorted(p.name for p in out.iterdir()) == [signals, "summary.json"]
    other = tmp_path / "mine"
    other.mkdir()
    (other / "notes.txt").write_text("keep me")
    one_line_exit_2(hil("sim", "--out", str(other), "--force"), "clears only a run directory")
    assert (other / "notes.txt").exists()


def test_can0_is_hinted_with_its_bitrate_line(tmp_path):
    from hil.bus.open import open_bus
    from hil.config.bus_profile import load_bus_profile
    from hil.errors import BusError

    try:
        bus = open_bus(load_bus_profile("can0"))
    except BusError as exc:
        assert "ip link set can0 type can bitrate 1000000" in str(exc)
        assert "modprobe" not in str(exc)
    else:  # a machine with a real can0
        bus.shutdown()
        pytest.skip("this machine has a can0")


@pytest.mark.parametrize("args, extra", [
    (["sim", "--signals", "signals.mf4"], "mdf"),
    (["sim", "--signals", "signals.parquet"], "parquet"),
    (["loop", "--traffic", "traffic.mf4"], "mdf"),
])
def test_a_missing_extra_is_one_line_naming_it(tmp_path, args, extra):
    hide = {"mdf": "asammdf", "parquet": "pyarrow"}[extra]
    code = (f"import sys; sys.modules[{hide!r}] = None; from hil.cli import main; "
            "sys.exit(main(sys.argv[1:]))")
    proc = subprocess.run([sys.executable, "-c", code, *args, "--out", str(tmp_path / "o")],
                          capture_output=True, text=True, timeout=120)
    one_line_exit_2(proc, f"install the {extra} extra", f"stabilizer-hil[{extra}]")
