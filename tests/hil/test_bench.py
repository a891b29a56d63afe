"""hil bench at its smallest sizes: structure and correctness facts only, never timing.

The machine is shared; timing figures belong to the benchmark's output. What is checked
here: every section is present, the bus-load arithmetic against a hand-computed frame,
no crash in the fuzz, nothing lost from any recording, every broken configuration gives
exit code 2 and one line.
"""

from __future__ import annotations

import json
import os

import pytest

from hil.bench import badconfig, busload, markdown, realtime, suite
from hil.loop import rt


def test_frame_bits_by_hand():
    # DLC 8: SOF..CRC 34 + 64 = 98 stuffable bits -> floor(97/4) = 24 stuff bits;
    # 47 fixed bits (incl. 3-bit interframe space) + 64 data + 24 = 135
    assert busload.frame_bits(8) == 135
    # DLC 0: 47 + 0 + floor(33/4) = 55
    assert busload.frame_bits(0) == 55
    with pytest.raises(ValueError):
        busload.frame_bits(9)


def test_bus_load_from_a_hand_written_log(tmp_path):
    log = tmp_path / "traffic.log"
    lines = []
    for k in range(10):  # 10 ticks: angles, rates, command; one status
        lines += [f"(1.{k:03d}) vcan0 200#{'00' * 8} T", f"(1.{k:03d}) vcan0 201#{'00' * 8} T",
                  f"(1.{k:03d}) vcan0 100#{'11' * 8} R"]
    lines.append("(1.010) vcan0 300#0000000000000000 T")
    log.write_text("\n".join(lines) + "\n")
    r = busload.bus_load(log, duration_s=0.01, ticks=10, rate_hz=1000.0)
    assert r["frames_total"] == 31
    assert r["frames_by_id"] == {"0x200": 10, "0x201": 10, "0x100": 10, "0x300": 1}
    assert r["bits_per_tick"] == 3 * 135
    assert r["periodic_bits_per_s"] == pytest.approx(135 / 0.01)
    assert r["load_percent"] == pytest.approx(100 * 31 * 135 / 0.01 / 1e6)
    assert r["max_loop_rate_hz"] == pytest.approx((1e6 - 13_500) / 405)


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("bench")
    result = suite.run_sections(out, suite.TINY, suite.SECTIONS, log=lambda _: None)
    return out, result


def test_bench_json_has_every_section_and_no_errors(tiny_run):
    out, result = tiny_run
    on_disk = json.loads((out / "bench.json").read_text())
    for name in suite.SECTIONS:
        assert name in on_disk, name
        assert "error" not in on_disk[name], on_disk[name].get("traceback")
    assert {"offline", "batch", "codec", "realtime", "lockstep"} <= set(on_disk)
    assert set(on_disk["reliability"]) >= {"fault_matrix", "fuzz", "soak", "bad_config"}
    # virtual and udp at 1 and 2 kHz, and udp again with plant and DSP pinned apart
    pinned = realtime.pinned_pair() is not None
    assert len(on_disk["realtime"]["runs"]) == (6 if pinned else 4)
    assert len(on_disk["realtime"]["bus_load"]) == 2
    assert [r["cpus"] is not None for r in on_disk["realtime"]["runs"]].count(True) == (
        2 if pinned else 0)
    for run in on_disk["realtime"]["runs"]:  # each with the machine's floor beside it
        assert run["floor"]["ticks"] == round(run["floor"]["rate_hz"] * suite.TINY.realtime_s)
        assert run["floor"]["tick_late_us"]["count"] == run["floor"]["ticks"]
    assert on_disk["machine"]["cores"] and on_disk["machine"]["git_commit"]
    text = markdown.render(on_disk, quick=True)
    for heading in ("Offline closed loop", "Batch", "Batched closed loop", "Executors",
                    "A campaign at scale", "Codec", "Realtime loop", "floor", "bus load",
                    "Lock-step", "Fault matrix", "fuzz", "Soak", "Bad configuration"):
        assert heading in text, heading


def test_realtime_runs_without_and_with_the_rt_knobs_each_with_its_floor(tiny_run):
    _, result = tiny_run
    plain, knobs = result["realtime"]["rt_knobs"]["runs"]
    assert plain["knobs"] == "none" and plain["rt"]["policy"] == "SCHED_OTHER"
    assert knobs["knobs"] == "--rt-priority 50 --lock-memory"
    if "refused" in knobs:  # a machine that does not allow them: the one-line refusal
        assert knobs["refused"].startswith("--") and "\n" not in knobs["refused"]
    else:
        assert knobs["rt"]["policy"] == "SCHED_FIFO" and knobs["rt"]["priority"] == 50
        assert knobs["rt"]["memory_locked"] is True
    for run in (plain, knobs):
        if "floor" in run:
            assert run["floor"]["ticks"] == round(1000 * suite.TINY.realtime_s)
    assert "Real-time knobs" in markdown.render(result, quick=True)
    after = rt.in_force()  # the knobs were put back after the pair
    assert after["policy"] == "SCHED_OTHER" and after["memory_locked"] is False


def test_bus_load_section_counts_three_frames_per_tick(tiny_run):
    _, result = tiny_run
    for load in result["realtime"]["bus_load"]:
        per_tick = sum(load["frames_by_id"].get(i, 0) for i in ("0x100", "0x200", "0x201"))
        # angles + rates every tick (plus the one before tick 0), one command per answered tick
        assert abs(per_tick - 3 * load["ticks"]) <= 3
        assert load["bits_per_tick"] == pytest.approx(per_tick * 135 / load["ticks"])


def test_offline_comparison_is_scored_against_the_reference(tiny_run):
    _, result = tiny_run
    v = result["offline"]["vs_scipy"]
    assert v["rk4_max_angle_error_rad"] < 1e-6
    for variant in v["scipy"].values():
        assert variant["max_angle_error_rad"] >= 0.0 and variant["rtol"] > 0


def test_batch_agrees_with_one_by_one(tiny_run):
    _, result = tiny_run
    # same physics, different gyro-noise generators: close, not equal
    assert result["batch"]["road_runs"]["max_final_q_az_difference_rad"] < 1e-3


def test_fuzz_never_crashes_and_nothing_is_lost(tiny_run):
    _, result = tiny_run
    fz = result["reliability"]["fuzz"]
    assert fz["crashes"] == 0 and fz["ended"] in ("completed", "fault")
    assert fz["frames_injected"] == suite.TINY.fuzz_frames
    assert fz["plant_rejected_total"] > 0
    assert fz["recording"]["rows_lost"] == 0 and fz["recording"]["frames_lost"] == 0


def test_fault_matrix_records_everything_and_the_watchdog_verdicts_hold(tiny_run):
    _, result = tiny_run
    cases = result["reliability"]["fault_matrix"]["cases"]
    assert len(cases) == 9
    for c in cases:
        assert c["recording"]["rows_lost"] == 0 and c["recording"]["frames_lost"] == 0, c
        assert c["within_limits"], c
        assert c["watchdog"]["verdict_ok"], c["watchdog"]
    by_case = {c["case"].split(" at ")[0]: c for c in cases}
    assert not by_case["none"]["watchdog"]["tripped"]
    assert by_case["DSP stall"]["watchdog"]["tripped"]
    assert by_case["DSP death"]["watchdog"]["tripped"]


def test_soak_recording_is_complete(tiny_run):
    _, result = tiny_run
    rec = result["reliability"]["soak"]["recording"]
    assert rec["rows_lost"] == 0 and rec["frames_lost"] == 0


def test_every_broken_config_gives_exit_2_and_one_line(tiny_run):
    _, result = tiny_run
    cases = result["reliability"]["bad_config"]["cases"]
    assert len(cases) == len(badconfig.CASES)
    for c in cases:
        assert c["exit_code"] == 2 and c["stderr_lines"] == 1, c
        assert c["no_traceback"] and c["names_file"] and c["names_key"], c


def test_memory_section_measures_each_run_in_its_own_process(tiny_run):
    _, result = tiny_run
    mem = result["memory"]
    for run in (mem["sim"]["short"], mem["sim"]["long"], mem["loop"]):
        assert run["exit_code"] == 0 and run["max_rss_kib"] > 0, run
    assert mem["sim"]["ratio_long_over_short"] > 0
    sizes = {x["signals"]: x for x in mem["formats"]}
    assert sizes["signals.csv"]["bytes_per_s"] > 0
    for name in ("signals.parquet", "signals.mf4"):
        assert sizes[name].get("skipped") or sizes[name]["bytes_per_s"] > 0
    assert result["reliability"]["soak"]["max_rss_kib"] > 0
    assert "Memory and recording size" in markdown.render(result, quick=True)


def test_a_childs_peak_memory_is_its_own_not_the_benchmarks():
    """Forked straight from a large process, a child's ru_maxrss starts at that process's
    size (Linux keeps the copied map's high-water mark through exec): the launcher of
    hil.bench.memory gives the run's own figure. Here the test process holds 400 MiB and
    the child 40 MiB."""
    import sys

    from hil.bench.memory import MeasuredChild

    ballast = bytearray(400 * 1024 * 1024)
    ballast[::4096] = b"\x01" * len(ballast[::4096])  # touched: resident
    child = MeasuredChild([sys.executable, "-c", "x = bytearray(40 << 20); "
                           "x[::4096] = b'1' * len(x[::4096])"])
    code, rss_kib = child.wait()
    assert code == 0
    assert 40 * 1024 < rss_kib < 200 * 1024, rss_kib
    assert len(ballast) == 400 * 1024 * 1024


def test_realtime_runs_the_same_run_without_and_with_the_live_status(tiny_run):
    _, result = tiny_run
    runs = result["realtime"]["status"]["runs"]
    assert [r["status"] for r in runs] == list(realtime.STATUS_WAYS.values())
    ticks = round(1000 * suite.TINY.realtime_s)
    for run in runs:  # the same run each way, each after its floor
        assert run["ticks"] == ticks and run["ended"] == "completed"
        assert run["floor"]["ticks"] == ticks
    quiet, viewer, thread = runs
    assert quiet["snapshots"] == 0 and quiet["show_us"] is None
    for run in (viewer, thread):  # the status was really taken, and each call timed
        assert run["snapshots"] >= 2 and run["show_us"]["calls"] == run["snapshots"]
    assert "### Live status" in markdown.render(result, quick=True)
    assert os.environ.get("HIL_STATUS") is None  # the forced terminal mode was put back
