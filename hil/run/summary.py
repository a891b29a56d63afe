"""summary.json, built in one place for every kind of run (offline, plant side, loop).

Every summary has the same head (mode, labels, preset, scenario, rate, duration, metric
window, metrics, plant counters, how it ended); each kind of run adds its own sections
(the offline run its tick count and times, the bridge its ``loop`` figures).
"""

from __future__ import annotations

from typing import Any

import can

from hil.bus.faults import FaultyBus
from hil.config.preset import Preset
from hil.config.scenarios import Scenario
from hil.loop import rt
from hil.loop.plant_side import PlantSide
from hil.record.recorder import Recorder
from plant import Plant


def plant_counters(plant: Plant) -> dict[str, Any]:
    """The plant's saturation and end-stop counters, for summary.json."""
    return {
        "saturated_ticks_az": plant.saturations_az,
        "saturated_ticks_el": plant.saturations_el,
        "saturated_s_az": plant.saturations_az * plant.dt_s,
        "saturated_s_el": plant.saturations_el * plant.dt_s,
        "end_stop_hits": plant.end_stop_hits,
    }


def gyro_drift(preset: Preset, scenario: Scenario,
               trends: dict[str, tuple[float, float] | None] | None = None) -> dict[str, Any]:
    """What the gyros' modelled bias alone does to the figures, per axis.

    The controllers hold their inertial-angle estimate (encoder at start + integrated gyro
    rate) on the reference, so a constant bias b makes the true angle drift by b*t: over
    Eq. 17's window that alone is a mean |error| of |b| * (mean t of the window)
    (``floor_mean_abs_error_rad``), and at the end of the run |b| * duration
    (``at_end_rad``), which keeps a step out of its 2 % band once it exceeds it.
    ``error_slope_rad_s`` and ``error_trend_r2`` are the least-squares line the run's error
    actually followed over the window (hil.record.metrics): where the slope is the bias's
    and the line explains most of the error, the drift sets the figures.
    """
    w0, w1 = scenario.window_s
    sensors = preset.plant.sensors
    out: dict[str, Any] = {}
    for axis in ("az", "el"):
        b = abs(getattr(sensors, axis).gyro_bias_rad_s)
        trend = (trends or {}).get(axis)
        out[axis] = {"bias_rad_s": b, "floor_mean_abs_error_rad": b * 0.5 * (w0 + w1),
                     "at_end_rad": b * scenario.duration_s,
                     "error_slope_rad_s": trend[0] if trend else None,
                     "error_trend_r2": trend[1] if trend else None}
    return out


def cut_off(scenario: Scenario, ticks: int, dt_s: float) -> dict[str, Any] | None:
    """None for a run that made every tick; else where it stopped and what its metrics miss:
    they are figures of the recorded part only (``window_complete``: Eq. 17's window was
    recorded to its end; ``step_reached``: the step command was)."""
    planned = int(round(scenario.duration_s / dt_s))
    if ticks >= planned:
        return None
    at_s = ticks * dt_s
    return {"at_s": at_s, "of_s": scenario.duration_s, "ticks": ticks, "ticks_planned": planned,
            "window_complete": at_s >= scenario.window_s[1] - 1e-9,
            "step_reached": (None if scenario.step_time_s is None
                             else at_s > scenario.step_time_s)}


def run_summary(preset: Preset, scenario: Scenario, *, mode: str, metrics: dict[str, Any],
                plant: dict[str, int], ended: str, labels: dict[str, Any] | None = None,
                error_trends: dict[str, tuple[float, float] | None] | None = None,
                **sections: Any) -> dict[str, Any]:
    """The summary of one run: the common head, then ``sections`` of the kind of run."""
    head: dict[str, Any] = {
        "mode": mode,
        **(labels or {}),
        "preset": preset.name,
        "scenario": scenario.spec.label,
        "rate_hz": preset.rate_hz,
        "duration_s": scenario.duration_s,
        "window_s": list(scenario.window_s),
        "mismatch": preset.mismatch.as_dict(),  # the plant's truth vs the DSP's model
    }
    if scenario.step_time_s is not None and scenario.step_rad is not None:
        head["step"] = {"time_s": scenario.step_time_s, "rad": list(scenario.step_rad)}
    if scenario.excitation_source is not None:
        head["excitation"] = scenario.excitation_source
    return {
        **head,
        "metrics": metrics,
        "plant": plant,
        "gyro_drift": gyro_drift(preset, scenario, error_trends),
        **sections,
        "ended": ended,
    }


def loop_section(side: PlantSide, recorder: Recorder, n_ticks: int, bus: can.BusABC,
                 wall_s: float, cpu_s: float) -> dict[str, Any]:
    """summary.json's ``loop``: what the plant side counted, the recording, the OS."""
    st = side.stats
    faults = sorted(side.supervisor.faults)
    loop: dict[str, Any] = {
        "ticks": st.ticks,
        "ticks_planned": n_ticks,
        "overruns": st.overruns,
        "tick_late_us": st.tick_late_us.summary(),
        "tick_work_us": st.work_us.summary(),
        "rtt_us": st.rtt_us.summary(),
        # disjoint: on time + late + missing = ticks (hil.loop.plant_side.LoopStats)
        "commands_counted": "each tick once: on_time (its command came before the tick was "
                            "stepped) + late (after) + missing (never) = ticks",
        "commands_on_time": st.commands_on_time,
        "commands_late": st.commands_late,
        "commands_missing": st.commands_missing,
        "commands_ahead": st.commands_ahead,
        "last_command_s": side.supervisor.last_valid_s if side.dsp_seen else None,
        "fraction_on_time": st.commands_on_time / st.ticks if st.ticks else None,
        "rejected": dict(st.rejected),
        "send_errors": st.send_errors,
        "recv_errors": st.recv_errors,
        "safe_state_entries": side.supervisor.safe_entries,
        "safe_states": [e for e in recorder.notable_events if e["kind"] == "safe_state"],
        "events": recorder.notable_events,
        "reenables": side.supervisor.reenables,
        "first_fault": side.supervisor.first_fault,
        # the gun on its end stop while the supervisor held zero torque (it fell there)
        "end_stop_hits_in_safe_state": st.end_stop_hits_safe,
        "first_end_stop_in_safe_state_s": st.first_end_stop_safe_s,
        "faults_active_at_end": faults,
        "safe_at_end": side.supervisor.safe,  # what hil.api.Bench carries into the next run
        "frames_logged": recorder.frames_logged,
        "signals_file": recorder.signals.path.name,
        "rows_logged": recorder.signals.rows_written,
        "events_logged": recorder.events_logged,
        "wall_time_s": wall_s,
        "loop_time_s": st.loop_s,
        # realtime: how far the last tick ended behind its place on the wall clock
        "behind_clock_s": (max(0.0, st.loop_s - st.ticks * side.dt_s)
                           if st.tick_late_us.count else None),
        "cpu_percent": 100.0 * cpu_s / wall_s if wall_s > 0 else None,
        "rt": rt.in_force(),  # the knobs in force for the loop thread (hil.loop.rt)
    }
    if st.os:
        loop["os"] = st.os  # what the machine took from the loop (hil.loop.osstat)
    if isinstance(bus, FaultyBus):
        loop["injected"] = dict(bus.injected)
    return loop
