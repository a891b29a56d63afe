"""What the live status shows, as a small dict of numbers taken between ticks.

Each builder reads counters the loops keep anyway (``LoopStats``, the supervisor, the
streaming metrics' running sums): O(1), no percentile scan (a Histogram percentile walks
100 000 bins), so it fits in the loop's slack. The keys are read by hil.live.text.
"""

from __future__ import annotations

from typing import Any

from hil.loop.dsp_side import DspSide
from hil.loop.plant_side import PlantSide
from hil.record.metrics import RunMetrics

Snapshot = dict[str, Any]


def _mu_theta_mrad(metrics: RunMetrics | None) -> list[float | None] | None:
    if metrics is None:
        return None
    return [None if v is None else v * 1e3 for v in metrics.mean_abs_error_so_far()]


def plant(side: PlantSide, metrics: RunMetrics | None, total_s: float,
          window_s: tuple[float, float] | None = None) -> Snapshot:
    """The plant side's status: ticks, overruns, worst lateness, commands, rejections,
    the safe state (first fault, since when) and mu_theta so far."""
    st = side.stats
    sup = side.supervisor
    late = st.tick_late_us
    return {
        "kind": "plant",
        "t_s": side.k * side.dt_s,
        "total_s": total_s,
        "ticks": st.ticks,
        "overruns": st.overruns,
        "worst_late_us": late.max_value if late.count else None,
        "on_time": st.commands_on_time,
        "late": st.commands_late,
        "missing": st.commands_missing,
        "rejected": sum(st.rejected.values()),
        "safe": sup.safe,
        "fault": sup.first_fault if sup.safe else None,
        "faults": sorted(sup.faults) if sup.safe else [],
        "safe_since_s": sup.safe_since_s,
        "safe_entries": sup.safe_entries,
        "mu_theta_mrad": _mu_theta_mrad(metrics),
        "window_s": list(window_s) if window_s is not None else None,
    }


def dsp(side: DspSide, total_s: float) -> Snapshot:
    """The software DSP's status: what it answered, rejected, clipped; the plant's state
    as its heartbeats say."""
    state = side.plant_state
    return {
        "kind": "dsp",
        "t_s": max(side.last_tick + 1, 0) * side.dt_s,
        "total_s": total_s,
        "ticks": max(side.last_tick + 1, 0),
        "answered": side.answered,
        "rejected": sum(side.rejected.values()),
        "clipped": side.clipped,
        "plant_state": None if state is None else state.name,
        "error": side.error,
    }


def offline(k: int, n_ticks: int, dt_s: float, metrics: RunMetrics | None,
            window_s: tuple[float, float] | None = None) -> Snapshot:
    """``hil sim``: no bus, no deadline; the bar is of ticks."""
    return {
        "kind": "sim",
        "t_s": k * dt_s,
        "total_s": n_ticks * dt_s,
        "ticks": k,
        "ticks_total": n_ticks,
        "mu_theta_mrad": _mu_theta_mrad(metrics),
        "window_s": list(window_s) if window_s is not None else None,
    }
