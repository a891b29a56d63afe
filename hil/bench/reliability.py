"""The reliability campaign: fault matrix, fuzzed frames, soak.

Fault matrix and fuzz run in fake time (:mod:`hil.testing.faketime`): real frames, real
codec, real plant and DSP, a clock that only moves when the loop waits; deterministic.
The soak runs in real time (its point is the wall clock and the memory).

Every verdict is computed from the run's own recording (signals.csv, summary.json,
traffic.log), nothing is asserted by hand:

- within limits: commanded torques within the wire's range, applied torques within the
  actuators' joint-side limits (azimuth N·η·T_max, elevation
  plant.actuators.el_joint_torque_max_nm at the row's angle), elevation within its travel;
- watchdog: from ``cmd_age_ticks`` (ticks since the tick the newest valid command
  answered). A run whose commands never aged past watchdog_ms + 1 tick must not trip; a
  gap longer than that must trip (and within that bound); DSP stall and death must trip;
- time to safe state: from the fault's onset (stall/death) and from the last valid
  command (every trip), ms;
- frames lost: signals.csv rows vs ticks, traffic.log lines vs frames handed to the
  recorder (``frames_logged``): both differences must be 0.
"""

from __future__ import annotations

import math
import random
from pathlib import Path
from typing import Any

import can
import numpy as np

from hil.testing.faketime import run_fake


def _preset_and_scenario(duration_s: float) -> tuple[Any, Any]:
    from hil.config import scenarios
    from hil.config.preset import load_preset

    preset = load_preset("bench")
    spec = scenarios.ScenarioSpec(name="step", duration_s=duration_s)
    return preset, scenarios.build(spec, preset.dt_s)


def fault_cases(duration_s: float, seed: int = 7) -> list[tuple[str, str]]:
    """(label, --faults text) of the matrix; stall and death at seeded random times."""
    rng = random.Random(seed)
    stall_at = round(rng.uniform(0.2, 0.6) * duration_s, 3)
    kill_at = round(rng.uniform(0.2, 0.8) * duration_s, 3)
    return [
        ("none", ""),
        ("drop 0.1 %", f"drop=0.001,seed={seed}"),
        ("drop 1 %", f"drop=0.01,seed={seed}"),
        ("drop 10 %", f"drop=0.1,seed={seed}"),
        ("delay 1-5 ticks (5 % of frames)", f"delay=0.05,delay_ticks=1-5,seed={seed}"),
        ("duplicate 1 %", f"duplicate=0.01,seed={seed}"),
        ("corrupt 1 %", f"corrupt=0.01,seed={seed}"),
        (f"DSP stall at {stall_at:g} s for 0.5 s",
         f"dsp_stall_at_s={stall_at},dsp_stall_for_s=0.5"),
        (f"DSP death at {kill_at:g} s", f"dsp_kill_at_s={kill_at}"),
    ]


def recording_check(out_dir: Path, summary: dict[str, Any]) -> dict[str, Any]:
    """Rows vs ticks and traffic.log lines vs frames_logged (both must differ by 0)."""
    loop = summary.get("loop") or {}
    with open(out_dir / "signals.csv", encoding="utf-8") as f:
        rows = sum(1 for _ in f) - 1
    with open(out_dir / "traffic.log", encoding="utf-8") as f:
        lines = sum(1 for line in f if line.strip())
    ticks = loop.get("ticks", 0)
    frames = loop.get("frames_logged", 0)
    return {"ticks": ticks, "rows": rows, "frames_logged": frames, "traffic_lines": lines,
            "rows_lost": ticks - rows, "frames_lost": frames - lines}


def limits_check(preset: Any, sig: dict[str, np.ndarray]) -> dict[str, Any]:
    import protocol
    from plant.actuators import el_joint_torque_max_nm

    act = preset.plant.actuator
    az_max = act.az.gear_ratio * act.az.efficiency * act.az.motor_torque_max_nm
    el_max = np.array([el_joint_torque_max_nm(float(q), act.el) for q in sig["q_el_rad"]])
    lo, hi = protocol.TORQUE_RANGE_NM
    tol = 1e-9
    cmd_ok = bool(np.all((sig["tau_cmd_az_nm"] >= lo) & (sig["tau_cmd_az_nm"] <= hi)
                         & (sig["tau_cmd_el_nm"] >= lo) & (sig["tau_cmd_el_nm"] <= hi)))
    az_ok = bool(np.all(np.abs(sig["tau_applied_az_nm"]) <= az_max * (1 + tol) + tol))
    el_ok = bool(np.all(np.abs(sig["tau_applied_el_nm"]) <= el_max * (1 + tol) + tol))
    el_deg = np.degrees(sig["q_el_rad"])
    travel = (math.degrees(preset.plant.travel.el_min_rad),
              math.degrees(preset.plant.travel.el_max_rad))
    el_travel_ok = bool(np.all((el_deg >= travel[0] - 1e-6) & (el_deg <= travel[1] + 1e-6)))
    return {"within_limits": cmd_ok and az_ok and el_ok and el_travel_ok,
            "commands_in_wire_range": cmd_ok, "applied_az_within_actuator": az_ok,
            "applied_el_within_actuator": el_ok, "elevation_within_travel": el_travel_ok,
            "elevation_deg_min_max": [float(el_deg.min()), float(el_deg.max())],
            "travel_deg": list(travel)}


def watchdog_check(preset: Any, sig: dict[str, np.ndarray], summary: dict[str, Any],
                   must_trip: bool, fault_at_s: float | None) -> dict[str, Any]:
    dt_s = preset.dt_s
    wd_ticks = preset.bridge.watchdog_ms / 1e3 / dt_s
    safe = np.asarray(sig["safe_state"]) > 0
    age_f = np.asarray(sig["cmd_age_ticks"], dtype=float)
    # NaN = no command yet: the gap then runs from the start of the run
    age = np.where(np.isfinite(age_f), age_f, np.asarray(sig["tick"]) + 1).astype(int)
    ks = int(np.argmax(safe)) if safe.any() else None
    before = age[:ks] if ks is not None else age
    gap = int(before.max()) if len(before) else 0
    loop = summary.get("loop") or {}
    first = loop.get("first_fault")
    tripped = ks is not None
    if not tripped:
        ok = gap <= wd_ticks + 1 and not must_trip
        why = "no trip; longest command gap within the watchdog" if ok else (
            "no trip although " + ("the fault must trip it" if must_trip else
                                   f"commands aged {gap} ticks > watchdog + 1"))
    elif first == "watchdog":
        ok = age[ks] >= wd_ticks - 1 and gap <= wd_ticks + 1
        why = (f"tripped at command age {int(age[ks])} ticks (watchdog {wd_ticks:g})" if ok
               else f"tripped at command age {int(age[ks])} ticks, gap before {gap}")
    else:
        ok = True
        why = f"tripped by {first} (not the watchdog)"
    out: dict[str, Any] = {
        "tripped": tripped, "first_fault": first, "must_trip": must_trip,
        "longest_gap_before_trip_ticks": gap, "watchdog_ticks": wd_ticks,
        "verdict_ok": bool(ok), "why": why,
        "safe_at_s": float(sig["t_s"][ks]) if ks is not None else None,
        "ms_from_last_valid_command_to_safe": float(age[ks] * dt_s * 1e3) if ks is not None
        else None,
        "ms_from_fault_to_safe": (float(sig["t_s"][ks] - fault_at_s) * 1e3
                                  if ks is not None and fault_at_s is not None else None),
    }
    return out


def fault_matrix(out_root: Path, duration_s: float = 10.0, seed: int = 7) -> dict[str, Any]:
    from hil.config.faults import parse_faults
    from hil.record.signals_file import read_signals

    preset, scenario = _preset_and_scenario(duration_s)
    rows = []
    for label, text in fault_cases(duration_s, seed):
        spec = parse_faults(text)
        out = out_root / ("fault-" + "".join(c if c.isalnum() else "_" for c in label))
        summary, _ = run_fake(preset, scenario, out, faults=spec)
        sig = read_signals(out / "signals.csv")
        fault_at = spec.dsp_stall_at_s if spec.dsp_stall_at_s is not None else spec.dsp_kill_at_s
        must = fault_at is not None
        loop = summary.get("loop") or {}
        rows.append({
            "case": label, "faults": text, "ended": summary.get("ended"),
            "exit_code": summary.get("exit_code"), "injected": loop.get("injected", {}),
            "rejected": loop.get("rejected", {}), "commands_late": loop.get("commands_late"),
            **limits_check(preset, sig),
            "watchdog": watchdog_check(preset, sig, summary, must, fault_at),
            "recording": recording_check(out, summary), "run_dir": str(out),
        })
    return {"what": f"fault matrix, fake time, step scenario, smc_rbf, bench preset, 1 kHz, "
                    f"{duration_s:g} s per case, faults on both directions of the plant's bus "
                    f"(hil.bus.faults.FaultyBus), seed {seed}", "time": "fake", "cases": rows}


def _fuzz_frames(rng: random.Random) -> can.Message:
    """One malformed (or accidentally well-formed) frame of a random kind."""
    from protocol.catalogue import layouts
    from protocol.e2e import profile2_crc

    lay = list(layouts().values())
    kind = rng.randrange(8)
    m = rng.choice(lay)
    data = bytearray(rng.getrandbits(8) for _ in range(8))
    if kind == 0:  # known ID, random payload (bad CRC nearly always)
        return can.Message(arbitration_id=m.frame_id, data=data, is_extended_id=False)
    if kind == 1:  # known ID, random payload with a valid CRC: range, counter, tick checks
        data[0] = profile2_crc(data, m.data_ids)
        return can.Message(arbitration_id=m.frame_id, data=data, is_extended_id=False)
    if kind == 2:  # wrong DLC
        return can.Message(arbitration_id=m.frame_id, data=data[:rng.randrange(8)],
                           is_extended_id=False)
    if kind == 3:  # unknown 11-bit ID
        known = {x.frame_id for x in lay}
        can_id = rng.randrange(0x800)
        while can_id in known:
            can_id = rng.randrange(0x800)
        return can.Message(arbitration_id=can_id, data=data, is_extended_id=False)
    if kind == 4:  # extended ID
        return can.Message(arbitration_id=m.frame_id | 0x10000, data=data, is_extended_id=True)
    if kind == 5:
        return can.Message(arbitration_id=m.frame_id, is_remote_frame=True, dlc=8,
                           is_extended_id=False)
    if kind == 6:
        return can.Message(arbitration_id=m.frame_id, is_error_frame=True, data=data,
                           is_extended_id=False)
    return can.Message(arbitration_id=m.frame_id, data=bytes(data) * 2, is_fd=True,
                       is_extended_id=False)


def fuzz(out_root: Path, n_frames: int = 100_000, per_tick: int = 9,
         seed: int = 1) -> dict[str, Any]:
    """``n_frames`` fuzzed frames from a third node on the bus during a live run."""
    n_ticks = math.ceil(n_frames / per_tick)
    preset, scenario = _preset_and_scenario(n_ticks * 1e-3)
    rng = random.Random(seed)
    sent = {"frames": 0, "send_errors": 0}

    def inject(k: int, rogue: can.BusABC) -> None:
        for _ in range(min(per_tick, n_frames - sent["frames"])):
            msg = _fuzz_frames(rng)
            sent["frames"] += 1
            try:
                rogue.send(msg)
            except (can.CanError, ValueError, OSError):
                sent["send_errors"] += 1

    out = out_root / "fuzz"
    summary, dsp = run_fake(preset, scenario, out, inject=inject)
    loop = summary.get("loop") or {}
    crashed = ((summary.get("cause") or {}).get("kind") == "crash"
               or summary.get("error") is not None)
    return {
        "what": f"{n_frames} fuzzed frames ({per_tick} after each tick, 8 kinds: random payload, "
                "random payload with valid CRC, wrong DLC, unknown ID, extended ID, remote, "
                "error, CAN FD) from a third node on the plant's virtual bus during a fake-time "
                f"realtime run of {n_ticks} ticks (seed {seed})",
        "time": "fake",
        "frames_injected": sent["frames"],
        "rogue_send_errors": sent["send_errors"],
        "crashes": int(crashed),
        "ended": summary.get("ended"),
        "error": summary.get("error"),
        "plant_rejected_by_reason": loop.get("rejected", {}),
        "plant_rejected_total": sum((loop.get("rejected") or {}).values()),
        "dsp_rejected_by_reason": dict(dsp.rejected),
        "safe_state_entries": loop.get("safe_state_entries"),
        "first_fault": loop.get("first_fault"),
        "recording": recording_check(out, summary),
        "run_dir": str(out),
    }


def soak(out_root: Path, duration_s: float = 600.0, rate_hz: float = 1000.0) -> dict[str, Any]:
    """A long realtime run on the virtual bus, ``hil loop`` in its own process: overruns,
    and that process's peak resident memory (nothing the benchmark holds counts)."""
    import json

    from hil.bench.memory import run_child

    out = out_root / "soak"
    child = run_child(["loop", "--duration-s", f"{duration_s:g}", "--rate-hz", f"{rate_hz:g}",
                       "--out", str(out), "--force", "--quiet"])
    summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    loop = summary.get("loop") or {}
    return {
        "what": f"realtime run, virtual bus, inline DSP, step scenario, {rate_hz:g} Hz, "
                f"{duration_s:g} s wall clock, as `hil loop` in its own process; max RSS = "
                "that process's ru_maxrss",
        "time": "real",
        "ticks": loop.get("ticks"),
        "overruns": loop.get("overruns"),
        "jitter_us": loop.get("tick_late_us"),
        "ended": summary.get("ended"),
        "exit_code": child["exit_code"],
        "max_rss_kib": child["max_rss_kib"],
        "recording": recording_check(out, summary),
        "run_dir": str(out),
    }
