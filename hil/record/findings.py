"""What was abnormal in a run, in words, from its summary.json: for the console summary
(hil.cli.console) and report.md alike.

Safe-state entries (time and cause, in the ``ended=`` words themselves), commands clipped
at the wire's limit, commands late or missing, rejected frames by reason, actuator
saturation time, faults injected, what was done to a replayed file, a cut-off run (its
metrics are of the recorded part only) and the modelled gyro drift where it, not the
controller, sets an axis's figures. Each is one line, indented by two spaces.
"""

from __future__ import annotations

from typing import Any

AXES = ("az", "el")
DRIFT_R2 = 0.5  # the error's straight line over the window explains at least this much
#: summary.json's cause kinds (hil.run.outcome.CAUSE_KINDS) in words
CAUSE_WORDS = {
    "dsp_died": "DSP died", "dsp_silent": "DSP silent", "dsp_fault": "DSP fault",
    "bad_frames": "bad frames", "bus_error": "bus error", "no_dsp": "no DSP",
    "crash": "crash", "config": "bad configuration", "plant_fmu": "plant FMU failed",
    "not_reenabled": "never re-enabled",
}


def _counts(d: dict[str, Any] | None) -> str:
    return ", ".join(f"{k} {v}" for k, v in sorted((d or {}).items()) if v) or "none"


def ended_said(summary: dict[str, Any]) -> list[str]:
    """What follows ``ended``: the cause with its time, then the safe state, in words."""
    said = []
    c = summary.get("cause")
    if c:
        said.append(f"{CAUSE_WORDS.get(c['kind'], c['kind'])} at {c['t_s']:.3f} s")
    loop = summary.get("loop") or {}
    safe = loop.get("safe_states") or []
    n = loop.get("safe_state_entries") or len(safe)
    if n:
        first = safe[0] if safe else {}
        fault = str(first.get("detail", loop.get("first_fault") or "?")).split(":")[0]
        at = f" at {first['t_s']:.3f} s" if "t_s" in first else ""
        again = f", {n} safe-state entries" if n > 1 else ""
        back = (f", re-enabled {loop.get('reenables')} time(s)" if loop.get("reenables") else
                ", still safe at the end")
        said.append(f"IN SAFE STATE{at} ({fault}){again}{back}")
    return said


def ended_text(summary: dict[str, Any]) -> str:
    """``ended=... (exit N)``, then the cause and the safe state, in the same words."""
    code = summary.get("exit_code")
    text = f"ended={summary.get('ended', '?')}" + (f" (exit {code})" if code is not None else "")
    said = ended_said(summary)
    return text + (": " + "; ".join(said) if said else "")


def cut_off_lines(summary: dict[str, Any]) -> list[str]:
    """A run that stopped early, or a step the run never reached."""
    out = []
    cut = summary.get("cut_off")
    w0, w1 = summary.get("window_s") or (0.0, 0.0)
    if cut:
        miss = []
        if not cut.get("window_complete"):
            miss.append(f"Eq. 17's window {w0:g}-{w1:g} s not recorded to its end")
        if cut.get("step_reached") is False:
            miss.append("the step was never commanded")
        out.append(f"  CUT OFF at {cut['at_s']:.3f} s of {cut['of_s']:g} s: the metrics are "
                   "of the recorded part only" + (f" ({'; '.join(miss)})" if miss else ""))
    step = summary.get("step")
    if step and not cut and step["time_s"] >= (summary.get("duration_s") or 0.0):
        out.append(f"  the step at {step['time_s']:g} s is not within the run "
                   f"({summary.get('duration_s'):g} s): no settling time or overshoot")
    return out


def _drifts_as_modelled(d: dict[str, Any]) -> bool:
    """The run's error drifted over the window at the modelled bias (within x2)."""
    b, slope = d.get("bias_rad_s") or 0.0, d.get("error_slope_rad_s")
    return bool(b) and slope is not None and 0.5 * b <= abs(slope) <= 2.0 * b


def drift_lines(summary: dict[str, Any]) -> list[str]:
    """Where the modelled gyro bias, not the controller, sets an axis's figures: the error
    drifts at the bias's rate and that drift alone gives most of mu_theta (or walks a step
    out of its 2 % band)."""
    out = []
    drift = summary.get("gyro_drift") or {}
    metrics = summary.get("metrics") or {}
    step = summary.get("step") or {}
    for i, axis in enumerate(AXES):
        d, m = drift.get(axis) or {}, metrics.get(axis) or {}
        if not _drifts_as_modelled(d):
            continue
        b = d["bias_rad_s"]
        mu = m.get("mean_abs_error_rad")
        r2 = d.get("error_trend_r2") or 0.0
        if mu and r2 >= DRIFT_R2:
            out.append(f"  {axis}: gyro drift: over the window the error is mostly a drift of "
                       f"{abs(d['error_slope_rad_s']):.2g} rad/s (R² {r2:.2f}), the modelled "
                       f"gyro bias's ({b:.2g} rad/s, integrated into the angle estimate): "
                       f"mu_theta {mu * 1e3:.3g} mrad is the bias's, not the controller's")
        band = 0.02 * abs((step.get("rad") or [0.0, 0.0])[i])
        end = d.get("at_end_rad") or 0.0
        if band and m.get("settling_time_s") is None and end > 0.5 * band:
            out.append(f"  {axis}: settling n/a with a gyro drift of {end * 1e3:.3g} mrad by "
                       f"the end of the run (2 % band: {band * 1e3:.3g} mrad): the modelled "
                       f"gyro bias ({b:.2g} rad/s) walks the gun out of the band")
    return out


def _safe_state_lines(summary: dict[str, Any]) -> list[str]:
    """The cause, each safe state in words (zero torque, until when), the end stop."""
    out = []
    loop = summary.get("loop") or {}
    c = summary.get("cause")
    if c:
        out.append(f"  CAUSE: {CAUSE_WORDS.get(c['kind'], c['kind'])} at {c['t_s']:.3f} s: "
                   f"{c['detail']}")
    start = loop.get("start_safe")
    if start:  # hil.run.start_safe
        at = start["reenabled_at_s"]
        out.append(f"  STARTED SAFE ({start['reason']}"
                   + (f" from {start['from_run']}" if start.get("from_run") else "")
                   + f"): zero torque for {start['ticks_held_safe']} ticks, "
                   + ("never re-enabled" if at is None else f"until re-enabled at {at:.3f} s"))
    back = [e for e in loop.get("events") or [] if e["kind"] == "reenable"]
    for e in loop.get("safe_states") or []:
        again = next((r for r in back if r["t_s"] >= e["t_s"]), None)
        until = ("from then on" if again is None
                 else f"until re-enabled at {again['t_s']:.3f} s")
        out.append(f"  SAFE STATE at {e['t_s']:.3f} s (tick {e['tick']}; {e['detail']}): "
                   f"zero torque {until}")
    hits = loop.get("end_stop_hits_in_safe_state") or 0
    if hits:
        out.append(f"  END STOP: at zero torque the gun fell onto its elevation end stop at "
                   f"{loop['first_end_stop_in_safe_state_s']:.3f} s ({hits} hit(s) in safe state)")
    return out


def dur_us(v: object) -> str:
    """A duration given in microseconds, in us, ms or s as its size asks."""
    if v is None or not isinstance(v, (int, float)) or v != v:
        return "n/a"
    if abs(v) < 1e3:
        return f"{v:.0f} us"
    if abs(v) < 1e6:
        return f"{v / 1e3:.3g} ms"
    return f"{v / 1e6:.3g} s"


def behind(loop: dict[str, Any], dt_s: float) -> bool:
    """The realtime loop fell behind the wall clock: overruns in 1 % of its ticks or more,
    or its last tick a tick or more past its place."""
    ticks = loop.get("ticks") or 0
    return bool(ticks) and ((loop.get("overruns") or 0) >= max(1, 0.01 * ticks)
                            or (loop.get("behind_clock_s") or 0.0) >= dt_s)


def commands_lines(summary: dict[str, Any]) -> list[str]:
    """Commands on time / late / missing (disjoint, adding up to the ticks), and in the same
    line the ticks against the wall clock; where the loop ran behind, what the machine took."""
    loop = summary.get("loop") or {}
    ticks = loop.get("ticks") or 0
    late, missing = loop.get("commands_late") or 0, loop.get("commands_missing") or 0
    ahead = loop.get("commands_ahead") or 0
    rate = summary.get("rate_hz") or 1000.0
    late_us = loop.get("tick_late_us") or {}
    if late_us.get("count"):
        clock = (f"; against the wall clock: {loop.get('overruns')} overruns, tick_late "
                 f"p99.9 {dur_us(late_us.get('p99.9'))}, max {dur_us(late_us.get('max'))}, "
                 f"{dur_us((loop.get('behind_clock_s') or 0.0) * 1e6)} behind at the end")
    else:
        clock = "; lock-step: not against the wall clock"
    ran_behind = bool(late_us.get("count")) and behind(loop, 1.0 / rate)
    mark = "  <--" if (late or missing or ahead or ran_behind) else ""
    out = [f"  commands: {loop.get('commands_on_time')} on time, {late} late, {missing} missing "
           f"of {ticks} ticks (on time: before the plant's tick)"
           + (f", {ahead} ahead of the plant" if ahead else "") + clock + mark]
    if ran_behind:
        os_ = loop.get("os") or {}
        delay = os_.get("run_delay_ms")
        if delay is None:
            out.append("  the loop ran behind the wall clock; what the machine took is not "
                       "measured here (loop.os)")
        else:
            out.append(f"  the loop ran behind the wall clock: the machine took "
                       f"{dur_us(delay * 1e3)} from it: loop.os.run_delay_ms (also "
                       f"loop.os: {os_.get('involuntary_switches')} involuntary switches, "
                       f"steal {dur_us((os_.get('steal_ms_all_cpus') or 0.0) * 1e3)} on all "
                       "CPUs)")
    return out


def abnormal_lines(summary: dict[str, Any]) -> list[str]:
    """Safe states, commands, rejections, clipping, saturation, injected faults."""
    out = _safe_state_lines(summary)
    loop = summary.get("loop") or {}
    for e in loop.get("events") or []:
        if e["kind"] in ("fault", "no_dsp", "crash", "reenable"):
            out.append(f"  {e['kind'].upper()} at {e['t_s']:.3f} s: {e['detail']}")
    if summary.get("error"):
        out.append(f"  ERROR: {summary['error']}")
    if loop:
        ticks = loop.get("ticks") or 0
        out += commands_lines(summary)
        out.append(f"  rejected frames: {_counts(loop.get('rejected'))}")
        if loop.get("send_errors") or loop.get("recv_errors"):
            out.append(f"  bus errors: {loop.get('send_errors')} send, "
                       f"{loop.get('recv_errors')} receive")
        at_limit = loop.get("commands_at_wire_limit") or {}
        if any(at_limit.values()):
            out.append(f"  CLIPPED: commands at the wire's torque limit in {ticks} ticks: "
                       f"{_counts(at_limit)} (the DSP's demand was beyond the wire's range)")
        if loop.get("injected"):
            out.append(f"  faults injected: {_counts(loop.get('injected'))}")
    dsp = summary.get("dsp") or {}
    if dsp.get("rejected"):
        out.append(f"  DSP rejected: {_counts(dsp.get('rejected'))}")
    if dsp.get("clipped"):
        out.append(f"  CLIPPED by the DSP to the wire's range: {dsp['clipped']} commands")
    if dsp.get("exit_code"):
        out.append(f"  DSP process exit code {dsp['exit_code']}")
    if dsp.get("died_at_s") is not None and (summary.get("cause") or {}).get("kind") != "dsp_died":
        out.append(f"  DSP DIED at {dsp['died_at_s']:.3f} s, after the cause above")
    beyond = summary.get("commands_at_wire_limit") or {}
    if any(beyond.values()) and not summary.get("quantize_wire"):
        out.append(f"  commands at or beyond the wire's torque range: {_counts(beyond)} ticks "
                   "(over the bus they are clipped: --quantize-wire runs it so)")
    if summary.get("commands_clipped_to_wire_range"):
        out.append(f"  CLIPPED to the wire's range: {summary['commands_clipped_to_wire_range']} "
                   "commands")
    if summary.get("commands_clipped_by_controller"):
        out.append(f"  controller output clipped to its torque limit in "
                   f"{summary['commands_clipped_by_controller']} ticks")
    plant = summary.get("plant") or {}
    sat = {a: plant.get(f"saturated_s_{a}") or 0.0 for a in AXES}
    if any(sat.values()):
        out.append(f"  actuator saturated: az {sat['az']:.3g} s, el {sat['el']:.3g} s")
    if plant.get("end_stop_hits") and not loop.get("end_stop_hits_in_safe_state"):
        out.append(f"  elevation end stop hit {plant['end_stop_hits']} times")
    return out


def all_lines(summary: dict[str, Any]) -> list[str]:
    """Every finding of ``summary`` (cut off, drift, abnormal, excitation notes)."""
    excitation = summary.get("excitation") or {}
    notes = [f"  excitation: {n}" for n in excitation.get("notes", [])]
    rebased = excitation.get("rebased_by_rad")
    if rebased:
        shifts = ", ".join(f"{k} {v * 1e3:.3g} mrad" for k, v in rebased.items())
        notes.append(f"  excitation: the replayed hull angles are rebased to start at 0: "
                     f"subtracted {shifts} (summary.json excitation.rebased_by_rad; "
                     "docs/excitation.md)")
    return cut_off_lines(summary) + drift_lines(summary) + abnormal_lines(summary) + notes
