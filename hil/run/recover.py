"""A killed run made whole: ``hil recover DIR`` (and ``hil report`` on such a directory).

A process killed outright (SIGKILL, the OOM killer, a power cut) runs no ``finally``: its
run directory keeps the running summary.json (hil.run.progress: ``"ended": "running"``,
refreshed every 0.5 s of run) and the rows on disk: every row but the last fraction of a
second (the writers hand their rows to the OS every 0.2 s of run, hil.record.rows), the
binary formats still as their raw spool. :func:`recover_run`:

1. refuses while the process that wrote the directory is still alive;
2. makes the final signals file (the format's ``recover``: a spool converted, whole rows
   only; a torn last CSV line cut);
3. recomputes the metrics from the rows that are there (hil.record.metrics.RunMetrics,
   the same streaming figures a complete run gets), the gyro-drift trend and ``cut_off``;
4. writes summary.json: everything the running summary had, the metrics, ``"ended":
   "killed"``, ``"exit_code": 137`` (a SIGKILL'd process's status, 128 + 9), and ``killed``:
   when (the last row's run time, the last refresh's wall time), the rows, what recovery did.
"""

from __future__ import annotations

import os
import socket
import time
from collections.abc import Callable
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import protocol
from hil.errors import ConfigError
from hil.record.formats.csv import cut_torn_line
from hil.record.jsonio import write_json
from hil.record.metrics import RunMetrics
from hil.record.rows import COLUMNS
from hil.record.signals_file import ReadNotes, iter_signals, signal_format
from hil.run.progress import wall_text
from hil.run.summary import cut_off

EXIT_KILLED = 137  # 128 + SIGKILL, what a shell reports for a killed process
TEXT_TRAFFIC = (".log", ".asc", ".csv")  # python-can's line-per-frame traffic formats


def process_alive(pid: int) -> bool:
    """True if ``pid`` is a live (not zombie) process on this machine."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # someone else's process: it exists
        return True
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
        return stat.rsplit(")", 1)[1].split()[0] != "Z"
    except (OSError, IndexError):
        return True


def is_killed_run(summary: dict[str, Any]) -> bool:
    """The summary of a run whose process was still running when the summary was last
    written (a live run, or a killed one)."""
    return summary.get("ended") == "running"


def check_not_alive(run_dir: Path, summary: dict[str, Any]) -> None:
    """Refuse (one line) a run directory whose process is still running here."""
    running = summary.get("running") or {}
    pid = running.get("pid")
    if (isinstance(pid, int) and running.get("host") == socket.gethostname()
            and pid != os.getpid() and process_alive(pid)):
        raise ConfigError(f"{run_dir}: the run is still going (pid {pid}, last refreshed "
                          f"{running.get('refreshed_at')}, {running.get('t_s', 0):g} s of "
                          "run): wait for it, or recover it once its process has died")


def _cut_traffic(run_dir: Path, name: Any) -> str | None:
    """A torn last frame line of a text traffic log cut (canplayer reads the rest); binary
    ones (.blf, .mf4) are left as the kill left them. None if the run has no traffic log."""
    if not isinstance(name, str) or not (run_dir / name).is_file():
        return None
    path = run_dir / name
    if path.suffix.lower() not in TEXT_TRAFFIC:
        return f"{name}: left as it is (binary: what the kill left may not open)"
    cut = cut_torn_line(path)
    return f"{name}: " + (f"a torn last line of {cut} bytes cut" if cut else "whole lines")


def _scenario_of(summary: dict[str, Any]) -> SimpleNamespace:
    """What the metrics and cut_off need of the scenario, from the summary's head."""
    step = summary.get("step") or {}
    return SimpleNamespace(window_s=tuple(summary.get("window_s") or (0.0, 0.0)),
                           step_time_s=step.get("time_s"),
                           step_rad=tuple(step["rad"]) if step.get("rad") else None,
                           duration_s=float(summary.get("duration_s") or 0.0))


def recover_run(run_dir: Path, summary: dict[str, Any],
                wall: Callable[[], float] = time.time) -> dict[str, Any]:
    """Make the killed run in ``run_dir`` (its running ``summary``) a complete one; returns
    the summary written. Errors are one line (:class:`ConfigError`)."""
    run_dir = Path(run_dir)
    check_not_alive(run_dir, summary)
    name = summary.get("signals_file")
    if not name:
        raise ConfigError(f"{run_dir}/summary.json: no signals_file: not a running summary")
    path = run_dir / str(name)
    fmt = signal_format(path)
    if not path.exists() and not any(p.exists() for p in fmt.pending(path)):
        raise ConfigError(f"{run_dir}: no {name} (nor its spool): nothing to recover")
    salvage = fmt.recover(path)
    traffic = _cut_traffic(run_dir, summary.get("traffic_file"))

    scenario = _scenario_of(summary)
    offline = summary.get("mode") == "offline"
    metrics = RunMetrics(scenario, wire_limit_nm=None if offline else
                         protocol.TORQUE_RANGE_NM[1])
    notes = ReadNotes()
    for chunk in iter_signals(path, columns=list(COLUMNS), notes=notes):
        for row in zip(*(chunk[c].tolist() for c in COLUMNS), strict=True):
            metrics.add(row)
    rate_hz = float(summary.get("rate_hz") or 1000.0)
    rows = metrics.rows
    running = summary.get("running") or {}
    out = {k: v for k, v in summary.items() if k != "ended"}  # "running" stays, as it was
    drift = out.get("gyro_drift") or {}
    for axis, trend in metrics.error_trends().items():
        if axis in drift:
            drift[axis]["error_slope_rad_s"] = trend[0] if trend else None
            drift[axis]["error_trend_r2"] = trend[1] if trend else None
    out.update({
        "metrics": metrics.result(),
        "ticks": rows,
        "cut_off": cut_off(scenario, rows, 1.0 / rate_hz),  # type: ignore[arg-type]
        "commands_at_wire_limit": None if offline else metrics.commands_at_wire_limit(),
        "killed": {
            "last_row_t_s": metrics.last_t_s if rows else None,
            "rows": rows,
            "ticks_at_last_refresh": running.get("ticks"),
            "last_refresh_at": running.get("refreshed_at"),
            "started_at": running.get("started_at"),
            "pid": running.get("pid"),
            "signals": salvage.note,
            "traffic": traffic,
            "unreadable_lines": notes.bad_lines,
            "recovered_at": wall_text(wall()),
        },
        "ended": "killed",
        "exit_code": EXIT_KILLED,
    })
    if out["commands_at_wire_limit"] is None:
        del out["commands_at_wire_limit"]
    write_json(run_dir / "summary.json", out)
    return out
