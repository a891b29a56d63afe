"""hil.api.asserts: each passes on a run inside its bound and fails naming the figure, the
bound and the run directory (summaries built by hand: the figures are the test's own)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from hil.api import asserts
from hil.api.run import Run


def axis(settling_s: float | None, mu_rad: float) -> dict[str, Any]:
    return {"settling_time_s": settling_s, "mean_abs_error_rad": mu_rad}


def run_of(tmp_path: Path, **loop: Any) -> Run:
    base = {"ticks": 1000, "commands_on_time": 1000, "commands_late": 0,
            "commands_missing": 0, "fraction_on_time": 1.0, "safe_state_entries": 0,
            "first_fault": None, "rejected": {}}
    summary = {"ended": "completed" if not loop.get("safe_state_entries") else "fault",
               "exit_code": 0, "duration_s": 4.0, "window_s": [2.4, 4.0],
               "metrics": {"az": axis(0.5, 2e-5), "el": axis(None, 3e-4)},
               "loop": {**base, **loop}}
    return Run(summary, tmp_path / "run-7")


def fails(fn: Any, *args: Any, **kw: Any) -> str:
    with pytest.raises(AssertionError) as info:
        fn(*args, **kw)
    return str(info.value)


def test_settling(tmp_path: Path) -> None:
    run = run_of(tmp_path)
    asserts.assert_settles_within(run, 0.5, axes=("az",))
    msg = fails(asserts.assert_settles_within, run, 0.4, axes=("az",))
    assert "az settling time 0.5 s > bound 0.4 s" in msg and str(tmp_path / "run-7") in msg
    assert "el never settles" in fails(asserts.assert_settles_within, run, 9.0)


def test_mu_theta(tmp_path: Path) -> None:
    run = run_of(tmp_path)
    asserts.assert_mu_theta_below(run, 3.1e-4)
    msg = fails(asserts.assert_mu_theta_below, run, 2.5e-4)
    assert "el mu_theta 0.3 mrad >= bound 0.25 mrad" in msg and "[2.4, 4.0]" in msg
    assert str(tmp_path / "run-7") in msg


def test_safe_state_on_time_and_rejections(tmp_path: Path) -> None:
    clean = run_of(tmp_path)
    asserts.assert_no_safe_state(clean)
    asserts.assert_commands_on_time(clean)
    asserts.assert_no_rejected_frames(clean)
    tripped = run_of(tmp_path, safe_state_entries=1, first_fault="watchdog")
    assert "1 safe state entry (bound 0), ended fault, first fault watchdog" in fails(
        asserts.assert_no_safe_state, tripped)
    late = run_of(tmp_path, commands_on_time=990, commands_late=7, commands_missing=3,
                  fraction_on_time=0.99)
    msg = fails(asserts.assert_commands_on_time, late, 0.995)
    assert "990 of 1000 ticks" in msg and "< bound 0.995" in msg and "missing 3" in msg
    asserts.assert_commands_on_time(late, 0.99)
    bad = run_of(tmp_path, rejected={"bad_crc": 4, "counter_jump": 0})
    assert "plant {'bad_crc': 4}" in fails(asserts.assert_no_rejected_frames, bad)


def test_an_offline_run_is_not_a_bridge_run(tmp_path: Path) -> None:
    run = Run({"ended": "completed", "exit_code": 0, "metrics": {}}, tmp_path)
    assert "not a bridge run" in fails(asserts.assert_no_safe_state, run)


def test_a_bench_opens_its_bus_once_for_many_runs(tmp_path: Path, monkeypatch) -> None:
    from hil.api import Bench
    from hil.run import bridge

    opened = []
    real = bridge.inline_buses

    def counting(profile: Any) -> Any:
        opened.append(profile.channel)
        return real(profile)

    monkeypatch.setattr(bridge, "inline_buses", counting)
    with Bench(out_dir=tmp_path) as bench:
        runs = [bench.run(mode="lockstep", duration_s=0.05) for _ in range(3)]
    assert len(opened) == 1
    assert [r.ended for r in runs] == ["completed"] * 3
    assert len({r.run_dir for r in runs}) == 3
