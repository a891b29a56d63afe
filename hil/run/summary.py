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
from hil.loop.plant_side import PlantSide
from hil.record.recorder import Recorder
from plant import Plant


def plant_counters(plant: Plant) -> dict[str, int]:
    """The plant's saturation and end-stop counters, for summary.json."""
    return {
        "saturated_ticks_az": plant.saturations_az,
        "saturated_ticks_el": plant.saturations_el,
        "end_stop_hits": plant.end_stop_hits,
    }


def run_summary(preset: Preset, scenario: Scenario, *, mode: str, metrics: dict[str, Any],
                plant: dict[str, int], ended: str, labels: dict[str, Any] | None = None,
                **sections: Any) -> dict[str, Any]:
    """The summary of one run: the common head, then ``sections`` of the kind of run."""
    return {
        "mode": mode,
        **(labels or {}),
        "preset": preset.name,
        "scenario": scenario.spec.label,
        "rate_hz": preset.rate_hz,
        "duration_s": scenario.duration_s,
        "window_s": list(scenario.window_s),
        "mismatch": preset.mismatch.as_dict(),  # the plant's truth vs the DSP's model
        "metrics": metrics,
        "plant": plant,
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
        "commands_on_time": st.commands_on_time,
        "commands_late": st.commands_late,
        "commands_missing": st.commands_missing,
        "commands_ahead": st.commands_ahead,
        "fraction_on_time": st.commands_on_time / st.ticks if st.ticks else None,
        "rejected": dict(st.rejected),
        "send_errors": st.send_errors,
        "recv_errors": st.recv_errors,
        "safe_state_entries": side.supervisor.safe_entries,
        "reenables": side.supervisor.reenables,
        "first_fault": side.supervisor.first_fault,
        "faults_active_at_end": faults,
        "frames_logged": recorder.frames_logged,
        "rows_logged": recorder.signals.rows_written,
        "events_logged": recorder.events_logged,
        "wall_time_s": wall_s,
        "loop_time_s": st.loop_s,
        "cpu_percent": 100.0 * cpu_s / wall_s if wall_s > 0 else None,
    }
    if st.os:
        loop["os"] = st.os  # what the machine took from the loop (hil.loop.osstat)
    if isinstance(bus, FaultyBus):
        loop["injected"] = dict(bus.injected)
    return loop
