"""The summary a run prints at its end: the figures, and every abnormal thing by name.

An engineer reads this at the end of each run on a bench day, so nothing abnormal may
hide in summary.json only (hil.record.findings says what, one line each): the ``ended=``
words name a safe state, a cut-off run is marked as such, and the metrics follow.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from hil.record.findings import AXES, ended_text
from hil.record.findings import all_lines as findings
from hil.record.findings import dur_us as _dur_us


def _fmt(v: object, unit: str = "", scale: float = 1.0) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "n/a"
    return f"{float(v) * scale:.4g}{unit}"  # type: ignore[arg-type]


def summary_lines(summary: dict[str, Any], out: Path | None = None) -> list[str]:
    """The lines :func:`print_summary` prints."""
    lines = [f"{summary.get('mode', 'run')}: preset={summary.get('preset')} "
             f"scenario={summary.get('scenario')} controller={summary.get('controller')} "
             f"{ended_text(summary)}"]
    metrics = summary.get("metrics") or {}
    for axis in AXES:
        m = metrics.get(axis) or {}
        lines.append(
            f"  {axis}: settling {_fmt(m.get('settling_time_s'), ' s')}, overshoot "
            f"{_fmt(m.get('overshoot'), ' %', 100)}, peak torque "
            f"{_fmt(m.get('peak_torque_nm'), ' N*m')}, "
            f"mu_theta {_fmt(m.get('mean_abs_error_rad'), ' mrad', 1e3)}"
            + ("  DIVERGED" if m.get("diverged") else ""))
    lines += findings(summary)
    loop = summary.get("loop")
    if loop:
        # overruns and tick_late are in the commands line (hil.record.findings)
        work = loop.get("tick_work_us") or {}  # realtime only
        lines.append(
            f"  loop: {loop.get('ticks')} ticks, rtt p99 "
            f"{_dur_us((loop.get('rtt_us') or {}).get('p99'))}"
            + (f", tick_work p99 {_dur_us(work.get('p99'))}" if work.get("count") else ""))
    if out is not None:
        name = summary.get("signals_file") or (loop or {}).get("signals_file") or "signals.csv"
        lines.append(f"  written: {out}/summary.json, {out}/{name}")
    return lines


def print_summary(summary: dict[str, Any], out: Path | None) -> None:
    """A few readable lines about a finished run (stdout)."""
    print("\n".join(summary_lines(summary, out)))
