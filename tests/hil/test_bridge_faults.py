"""The bridge under faults, in fake time: watchdog, re-enable, fault injection, bad frames.

Every run here is a real plant + software DSP exchanging encoded frames over python-can's
virtual bus; only time is fake (tests/hil/fakes.py), so nothing depends on the machine's
speed and nothing asserts on it.
"""

from __future__ import annotations

import json

import can
import numpy as np
import pytest

import protocol
from hil.config.faults import FaultSpec, parse_faults
from hil.record.signals_file import read_signals
from tests.hil.fakes import run_fake_loop


def events(out):
    return [json.loads(line) for line in (out / "events.jsonl").read_text().splitlines()]


def test_clean_realtime_run_in_fake_time_has_every_command_on_time(tmp_path):
    summary, dsp = run_fake_loop(tmp_path, duration_s=0.5)
    loop = summary["loop"]
    assert summary["ended"] == "completed" and summary["exit_code"] == 0
    assert loop["ticks"] == 500 and loop["commands_on_time"] == 500
    assert loop["rejected"] == {} and loop["safe_state_entries"] == 0
    sig = read_signals(tmp_path / "signals.csv")
    assert len(sig["tick"]) == 500 and np.all(sig["cmd_age_ticks"] == 0)


def test_watchdog_trips_on_a_stalled_dsp_and_never_resumes_by_itself(tmp_path):
    spec = FaultSpec(dsp_stall_at_s=0.3, dsp_stall_for_s=0.2)
    summary, _ = run_fake_loop(tmp_path, duration_s=1.0, faults=spec)
    ev = events(tmp_path)
    safe = [e for e in ev if e["kind"] == "safe_state"]
    assert len(safe) == 1 and safe[0]["detail"].startswith("watchdog")
    # the watchdog (5 ms) trips within a few ticks of the stall
    watchdog_ms = 5.0
    assert 0.3 < safe[0]["t_s"] <= 0.3 + watchdog_ms / 1e3 + 0.002
    sig = read_signals(tmp_path / "signals.csv")
    after = sig["t_s"] > safe[0]["t_s"] + 0.001
    # the DSP answers again after 0.5 s, but the plant stays safe at zero torque
    assert np.all(sig["safe_state"][after] == 1)
    assert np.all(sig["tau_cmd_az_nm"][after] == 0.0) and np.all(sig["tau_cmd_el_nm"][after] == 0.0)
    assert summary["exit_code"] == 1 and summary["loop"]["first_fault"] == "watchdog"
    assert summary["loop"]["reenables"] == 0


def test_explicit_reenable_from_the_dsp_leaves_safe_state(tmp_path):
    spec = FaultSpec(dsp_stall_at_s=0.3, dsp_stall_for_s=0.1)
    summary, _ = run_fake_loop(tmp_path, duration_s=1.0, faults=spec, reenable_after_ms=100)
    kinds = [e["kind"] for e in events(tmp_path)]
    assert kinds.count("safe_state") == 1 and kinds.count("reenable") == 1
    assert kinds.index("safe_state") < kinds.index("reenable")
    sig = read_signals(tmp_path / "signals.csv")
    assert sig["safe_state"][-1] == 0 and np.any(sig["safe_state"] == 1)
    assert summary["loop"]["reenables"] == 1


@pytest.mark.parametrize(
    "spec_text, injected_key",
    [
        ("drop=0.05,seed=1", "dropped"),
        ("delay=0.05,delay_ticks=1-3,seed=2", "delayed"),
        ("duplicate=0.05,seed=3", "duplicated"),
        ("corrupt=0.05,seed=4", "corrupted"),
    ],
)
def test_every_fault_injection_kind_is_survived_and_recorded(tmp_path, spec_text, injected_key):
    spec = parse_faults(spec_text)
    summary, _ = run_fake_loop(tmp_path, duration_s=1.0, faults=spec)
    loop = summary["loop"]
    assert loop["injected"][injected_key] > 0
    assert summary["ended"] == "completed"
    sig = read_signals(tmp_path / "signals.csv")
    assert len(sig["tick"]) == loop["ticks"] == 1000  # nothing lost from the recording
    # torques stay within the wire range, the elevation within its end stops
    lo, hi = protocol.TORQUE_RANGE_NM
    assert np.all((sig["tau_cmd_az_nm"] >= lo) & (sig["tau_cmd_az_nm"] <= hi))
    assert np.all(np.degrees(sig["q_el_rad"]) <= 20.0 + 1e-6)
    assert np.all(np.degrees(sig["q_el_rad"]) >= -9.0 - 1e-6)
    if injected_key in ("dropped", "duplicated", "corrupted"):
        # 5 % of frames: far from 5 lost commands in a row (watchdog) or 10 bad in a row
        assert loop["first_fault"] is None, loop["first_fault"]
    if injected_key == "corrupted":
        assert loop["rejected"].get("bad_crc", 0) > 0
    if injected_key == "duplicated":
        assert loop["rejected"].get("counter_repeat", 0) > 0
    # on time, late and missing are disjoint: a dropped frame's command never comes, a
    # delayed one comes after its tick was stepped
    assert loop["commands_on_time"] + loop["commands_late"] + loop["commands_missing"] == 1000
    if injected_key == "dropped":
        assert loop["commands_missing"] > 0
    if injected_key == "delayed":
        assert loop["commands_late"] > 0


def _bad_frames():
    good = protocol.encode(protocol.TorqueCommand(tick_echo=0, mode=protocol.Mode.ENABLE,
                                                  tau_az_nm=0.0, tau_el_nm=0.0, counter=0))
    data = bytearray(good.data)
    bad_crc = bytearray(data)
    bad_crc[0] ^= 0xFF
    out_of_range = _with_raw_torque(32600)  # 32600 * 2 N*m = 65.2 kN*m > 65 kN*m
    return {
        "bad_crc": can.Message(arbitration_id=0x100, data=bad_crc, is_extended_id=False),
        "wrong_dlc": can.Message(arbitration_id=0x100, data=data[:5], is_extended_id=False),
        "unknown_id": can.Message(arbitration_id=0x7FF, data=data, is_extended_id=False),
        "out_of_range": out_of_range,
        "remote_or_error_frame": can.Message(arbitration_id=0x100, is_remote_frame=True,
                                             dlc=8, is_extended_id=False),
    }


def _with_raw_torque(raw: int) -> can.Message:
    """A DSP_TorqueCmd whose tau_az raw value lies beyond the DBC range, CRC made valid."""
    from protocol.catalogue import layouts
    from protocol.e2e import profile2_crc

    counter = 5
    payload = bytearray(8)
    payload[1] = (int(protocol.Mode.ENABLE) << 4) | counter
    payload[2:4] = raw.to_bytes(2, "little", signed=True)
    payload[0] = profile2_crc(payload, layouts()["DSP_TorqueCmd"].data_ids)
    return can.Message(arbitration_id=0x100, data=payload, is_extended_id=False)


def test_every_bad_frame_kind_is_rejected_by_reason_and_the_run_continues(tmp_path):
    bad = _bad_frames()
    kinds = list(bad)

    def inject(k, rogue):
        if 100 <= k < 100 + 5 * len(kinds):
            rogue.send(bad[kinds[(k - 100) // 5]])

    summary, _ = run_fake_loop(tmp_path, duration_s=0.5, inject=inject)
    rejected = summary["loop"]["rejected"]
    for reason in ("bad_crc", "wrong_dlc", "unknown_id", "remote_or_error_frame", "out_of_range"):
        assert rejected.get(reason) == 5, (reason, rejected)
    assert rejected.get("out_of_range") == 5, rejected
    assert summary["ended"] == "completed" and summary["loop"]["safe_state_entries"] == 0
    logged = [e for e in events(tmp_path) if e["kind"] == "rejected"]
    assert len(logged) == sum(rejected.values())


def test_enough_bad_frames_in_a_row_trip_the_watchdog(tmp_path):
    junk = can.Message(arbitration_id=0x100, data=bytes(8), is_extended_id=False)

    def inject(k, rogue):
        if k == 200:
            for _ in range(12):
                rogue.send(junk)

    summary, _ = run_fake_loop(tmp_path, duration_s=0.4, inject=inject)
    assert summary["loop"]["first_fault"] == "bad_frames"
    assert summary["exit_code"] == 1


def test_stale_counter_is_rejected(tmp_path):
    """A valid command replayed later (same counter as one already seen) is not accepted."""
    captured = {}

    def inject(k, rogue):
        if k == 50:
            msg = rogue.recv(0.0)
            while msg is not None:
                if msg.arbitration_id == 0x100:
                    captured["cmd"] = msg
                msg = rogue.recv(0.0)
        if k == 60 and "cmd" in captured:
            rogue.send(captured["cmd"])

    summary, _ = run_fake_loop(tmp_path, duration_s=0.2, inject=inject)
    rejected = summary["loop"]["rejected"]
    assert "cmd" in captured
    assert rejected.get("counter_repeat", 0) + rejected.get("counter_jump", 0) >= 1


def test_dsp_killed_mid_run_puts_the_plant_safe_and_the_recording_is_complete(tmp_path):
    summary, dsp = run_fake_loop(tmp_path, duration_s=1.0, faults=FaultSpec(dsp_kill_at_s=0.5))
    assert dsp.dead
    assert summary["loop"]["first_fault"] == "watchdog"
    sig = read_signals(tmp_path / "signals.csv")
    assert len(sig["tick"]) == 1000
    assert np.all(sig["tau_cmd_az_nm"][sig["t_s"] > 0.51] == 0.0)


def test_lockstep_times_out_on_a_dead_dsp_as_a_fault(tmp_path):
    summary, _ = run_fake_loop(tmp_path, duration_s=1.0, mode="lockstep",
                               faults=FaultSpec(dsp_kill_at_s=0.3))
    assert summary["ended"] == "fault" and summary["exit_code"] == 1
    assert summary["loop"]["first_fault"] == "lockstep_timeout"
    assert summary["cause"]["kind"] == "dsp_died" and summary["cause"]["t_s"] == 0.3
    sig = read_signals(tmp_path / "signals.csv")
    assert len(sig["tick"]) == summary["loop"]["ticks"] == 300


def test_a_bus_that_goes_away_ends_the_run_safe_with_a_complete_recording(tmp_path):
    from tests.hil.fakes import DyingBus

    summary, _ = run_fake_loop(tmp_path, duration_s=1.0,
                               wrap_plant_bus=lambda bus: DyingBus(bus, fail_after=600))
    assert summary["ended"] == "bus" and summary["exit_code"] == 3
    assert summary["cause"]["kind"] == "bus_error"
    assert "bus_error" in summary["loop"]["faults_active_at_end"]
    ticks = summary["loop"]["ticks"]
    assert 0 < ticks < 1000
    sig = read_signals(tmp_path / "signals.csv")
    assert len(sig["tick"]) == ticks
    assert any(e["kind"] == "safe_state" for e in events(tmp_path))


def test_a_controller_that_dies_puts_the_plant_safe(tmp_path):
    def patch(dsp):
        update = dsp.controller.update

        def dying(t_s, meas):
            if t_s >= 0.3:
                raise FloatingPointError("overflow in the network weights")
            return update(t_s, meas)

        dsp.controller.update = dying

    summary, dsp = run_fake_loop(tmp_path, duration_s=0.6, patch_dsp=patch)
    assert dsp.state == protocol.State.FAULT and "overflow" in dsp.error
    assert summary["loop"]["first_fault"] in ("dsp_fault", "watchdog")
    sig = read_signals(tmp_path / "signals.csv")
    assert np.all(sig["tau_cmd_az_nm"][sig["t_s"] > 0.31] == 0.0)
    assert len(sig["tick"]) == 600
