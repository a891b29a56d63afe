"""What the console and summary.json say happened (issue 26, item 4): ``ended`` matching
``exit_code``, the cause with its time, the safe state in words, disjoint command counts,
the ticks against the wall clock. Fake time (tests/hil/fakes.py), nothing timed for real."""

from __future__ import annotations

import re

import pytest

from hil.cli.console import summary_lines
from hil.config import scenarios
from hil.config.faults import FaultSpec, parse_faults
from hil.config.preset import load_preset
from hil.record.findings import dur_us
from hil.run import sim
from hil.run.outcome import CAUSE_KINDS, EXIT_CODES, plant_outcome
from tests.hil.fakes import run_fake_loop


def _disjoint(loop):
    return loop["commands_on_time"] + loop["commands_late"] + loop["commands_missing"]


@pytest.fixture(scope="module")
def killed(tmp_path_factory):
    """A 3 s step run whose software DSP is killed at 1 s: the gun, at zero torque, falls."""
    out = tmp_path_factory.mktemp("killed")
    summary, _ = run_fake_loop(out, duration_s=3.0, faults=FaultSpec(dsp_kill_at_s=1.0))
    return summary, summary_lines(summary, out)


def test_a_dsp_kill_ends_fault_exit_1_with_the_dsp_s_death_as_cause(killed):
    summary, _ = killed
    assert summary["ended"] == "fault" and summary["exit_code"] == 1
    cause = summary["cause"]
    assert cause["kind"] == "dsp_died" and cause["t_s"] == pytest.approx(1.0)
    # the watchdog detected it within its 5 ms, a tick later at most
    safe = summary["loop"]["safe_states"]
    assert len(safe) == 1 and 1.0 < safe[0]["t_s"] <= 1.0 + 0.005 + 0.001
    assert "watchdog" in cause["detail"]


def test_a_dsp_kill_counts_every_tick_once(killed):
    loop = killed[0]["loop"]
    assert _disjoint(loop) == loop["ticks"] == 3000
    # 1000 ticks answered (0 .. 999), none after
    assert loop["commands_on_time"] == 1000 and loop["commands_missing"] == 2000
    assert loop["commands_late"] == 0
    assert "on_time" in loop["commands_counted"] and "= ticks" in loop["commands_counted"]


def test_the_console_names_the_death_the_safe_state_and_the_end_stop(killed):
    summary, lines = killed
    assert "ended=fault (exit 1): DSP died at 1.000 s" in lines[0], lines[0]
    assert any(x.startswith("  CAUSE: DSP died at 1.000 s: the software DSP was killed") for x
               in lines), lines
    safe = [x for x in lines if x.startswith("  SAFE STATE at 1.00")]
    assert len(safe) == 1 and "watchdog: no valid command" in safe[0], lines
    assert safe[0].endswith("zero torque from then on"), safe[0]
    hits = summary["loop"]["end_stop_hits_in_safe_state"]
    assert hits >= 1 and summary["plant"]["end_stop_hits"] >= hits
    fell = [x for x in lines if x.startswith("  END STOP:")]
    assert len(fell) == 1 and "fell onto its elevation end stop" in fell[0], lines
    assert "1000 on time, 0 late, 2000 missing of 3000 ticks" in "\n".join(lines)


def test_late_and_missing_are_disjoint_and_add_up_to_the_ticks(tmp_path):
    # delays make commands late (they come after their tick), drops make them missing;
    # the old count took every not-on-time tick as late, missing ones twice
    summary, _ = run_fake_loop(tmp_path, duration_s=1.0,
                               faults=parse_faults("delay=0.05,delay_ticks=1-3,drop=0.02,seed=5"))
    loop = summary["loop"]
    assert loop["commands_late"] > 0 and loop["commands_missing"] > 0
    assert _disjoint(loop) == loop["ticks"] == 1000


def test_a_re_enabled_safe_state_says_until_when(tmp_path):
    summary, _ = run_fake_loop(tmp_path, duration_s=1.0, reenable_after_ms=100,
                               faults=FaultSpec(dsp_stall_at_s=0.3, dsp_stall_for_s=0.1))
    assert summary["ended"] == "fault" and summary["exit_code"] == 1
    assert summary["cause"]["kind"] == "dsp_silent"
    lines = summary_lines(summary, tmp_path)
    safe = [x for x in lines if x.startswith("  SAFE STATE at")]
    assert len(safe) == 1 and re.search(r"zero torque until re-enabled at 0\.\d{3} s$", safe[0])


def test_a_crash_is_ended_fault_with_cause_crash(tmp_path):
    def inject(k, bus):
        if k == 200:
            raise RuntimeError("boom")

    from hil.testing.faketime import run_fake

    p = load_preset("bench")
    sc = scenarios.build(scenarios.ScenarioSpec("step", duration_s=0.5), p.dt_s)
    summary, _ = run_fake(p, sc, tmp_path, inject=inject)
    assert summary["ended"] == "fault" and summary["exit_code"] == 1
    assert summary["cause"]["kind"] == "crash" and "boom" in summary["cause"]["detail"]
    assert summary["cause"]["t_s"] == pytest.approx(0.2)


def test_a_clean_run_and_an_offline_run_end_completed_0_without_a_cause(tmp_path):
    summary, _ = run_fake_loop(tmp_path / "loop", duration_s=0.3)
    assert (summary["ended"], summary["exit_code"], summary["cause"]) == ("completed", 0, None)
    assert _disjoint(summary["loop"]) == summary["loop"]["ticks"] == 300
    p = load_preset("bench")
    sc = scenarios.build(scenarios.ScenarioSpec("step", duration_s=0.3), p.dt_s)
    off = sim.run_offline(p, sc, "smc_rbf", tmp_path / "sim", keep_signals=False).summary
    assert (off["ended"], off["exit_code"], off["cause"]) == ("completed", 0, None)


@pytest.mark.parametrize("stop, events, ended", [
    (None, [], "completed"),
    (None, [{"kind": "safe_state", "t_s": 0.5, "detail": "bad_frames: 10 rejected"}], "fault"),
    ("interrupted", [{"kind": "safe_state", "t_s": 0.5, "detail": "interrupted: SIGINT"}],
     "interrupted"),
    ("bus_error", [{"kind": "safe_state", "t_s": 0.5, "detail": "bus_error: receive"}], "bus"),
    ("no_dsp", [{"kind": "no_dsp", "t_s": 0.0, "detail": "no DSP heard within 2 s"}], "fault"),
])
def test_every_plant_outcome_is_of_the_vocabulary(stop, events, ended):
    got, cause = plant_outcome(stop, events, None)
    assert got == ended and got in EXIT_CODES
    assert cause is None or cause["kind"] in CAUSE_KINDS
    if ended == "interrupted":
        assert cause is None  # the signal's own trip is not a fault's cause


def test_a_loop_that_falls_behind_says_overruns_lateness_and_points_to_loop_os(tmp_path):
    # every tick "costs" 2 ms of fake time at 1 kHz: the loop falls 1 ms further behind each
    # tick, though every command still answers its tick in time for the plant
    clock = []

    def slow(k, bus):
        clock[0].advance(0.002)

    from hil.testing.faketime import run_fake

    p = load_preset("bench")
    sc = scenarios.build(scenarios.ScenarioSpec("step", duration_s=0.5), p.dt_s)
    summary, _ = run_fake(p, sc, tmp_path, inject=slow,
                          patch_dsp=lambda dsp: clock.append(dsp.clock))
    loop = summary["loop"]
    assert loop["commands_on_time"] == loop["ticks"] == 500
    assert loop["overruns"] >= 490 and loop["behind_clock_s"] > 0.4
    lines = summary_lines(summary, tmp_path)
    cmd = next(x for x in lines if x.startswith("  commands:"))
    assert "500 on time" in cmd and "overruns" in cmd and "tick_late" in cmd, cmd
    assert "behind at the end" in cmd and "e+" not in cmd, cmd
    assert re.search(r"max \d+(\.\d+)? ms", cmd), cmd  # ~0.5 s of lateness: in ms
    pointer = next(x for x in lines if x.startswith("  the loop ran behind the wall clock"))
    assert "loop.os" in pointer, pointer


def test_large_latenesses_are_in_ms_or_s():
    assert dur_us(4.348e6) == "4.35 s"
    assert dur_us(23_300.0) == "23.3 ms"
    assert dur_us(270.0) == "270 us"
    assert dur_us(None) == "n/a"


def test_the_replay_s_rebasing_is_one_console_line():
    summary = {"mode": "offline", "excitation": {
        "rebased_by_rad": {"yaw": 0.0, "pitch": 0.0095, "roll": -0.0012}}}
    said = [x for x in summary_lines(summary) if "rebased" in x]
    assert len(said) == 1 and "pitch 9.5 mrad" in said[0] and "roll -1.2 mrad" in said[0]


def test_a_silence_before_the_dsp_s_death_stays_the_cause():
    from hil.run.outcome import dsp_died

    # a loaded machine: the watchdog tripped at 8 ms, the DSP process died at 1 s
    early = {"ended": "fault", "exit_code": 1, "dsp": {},
             "cause": {"kind": "dsp_silent", "t_s": 0.008, "detail": "no valid command"}}
    dsp_died(early, 1.0, "the DSP process died (exit code 137)")
    assert early["cause"]["kind"] == "dsp_silent" and early["dsp"]["died_at_s"] == 1.0
    assert any(x.startswith("  DSP DIED at 1.000 s") for x in summary_lines(early))
    # the silence from the death on is the death
    late = {"ended": "fault", "exit_code": 1, "dsp": {},
            "cause": {"kind": "dsp_silent", "t_s": 1.004, "detail": "no valid command"}}
    dsp_died(late, 1.0, "killed")
    assert late["cause"]["kind"] == "dsp_died" and late["cause"]["t_s"] == 1.0
    assert "detected at 1.004 s" in late["cause"]["detail"]
