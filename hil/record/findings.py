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


def _counts(d: dict[str, Any] | None) -> str:
    return ", ".join(f"{k} {v}" for k, v in sorted((d or {}).items()) if v) or "none"


def ended_text(summary: dict[str, Any]) -> str:
    """``ended=...``, with the safe state named in the same words when there was one."""
    ended = summary.get("ended", "?")
    loop = summary.get("loop") or {}
    safe = loop.get("safe_states") or []
    n = loop.get("safe_state_entries") or len(safe)
    if not n:
        return f"ended={ended}"
    first = safe[0] if safe else {}
    cause = str(first.get("detail", loop.get("first_fault") or "?")).split(":")[0]
    at = f" at {first['t_s']:.3f} s" if "t_s" in first else ""
    again = f", {n} safe-state entries" if n > 1 else ""
    back = (f", re-enabled {loop.get('reenables')} time(s)" if loop.get("reenables") else
            ", still safe at the end")
    return f"ended={ended} IN SAFE STATE: {cause}{at}{again}{back}"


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


def abnormal_lines(summary: dict[str, Any]) -> list[str]:
    """Safe states, commands, rejections, clipping, saturation, injected faults."""
    out = []
    loop = summary.get("loop") or {}
    for e in loop.get("safe_states") or []:
        out.append(f"  SAFE STATE at {e['t_s']:.3f} s (tick {e['tick']}): {e['detail']}")
    for e in loop.get("events") or []:
        if e["kind"] in ("fault", "no_dsp", "crash", "reenable"):
            out.append(f"  {e['kind'].upper()} at {e['t_s']:.3f} s: {e['detail']}")
    if summary.get("error"):
        out.append(f"  ERROR: {summary['error']}")
    if loop:
        ticks = loop.get("ticks") or 0
        late, missing = loop.get("commands_late") or 0, loop.get("commands_missing") or 0
        ahead = loop.get("commands_ahead") or 0
        mark = "" if not (late or missing or ahead) else "  <--"
        out.append(f"  commands: {loop.get('commands_on_time')} of {ticks} on time, {late} late, "
                   f"{missing} missing" + (f", {ahead} ahead of the plant" if ahead else "")
                   + mark)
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
    if plant.get("end_stop_hits"):
        out.append(f"  elevation end stop hit {plant['end_stop_hits']} times")
    return out


def all_lines(summary: dict[str, Any]) -> list[str]:
    """Every finding of ``summary`` (cut off, drift, abnormal, excitation notes)."""
    notes = [f"  excitation: {n}" for n in (summary.get("excitation") or {}).get("notes", [])]
    return cut_off_lines(summary) + drift_lines(summary) + abnormal_lines(summary) + notes
