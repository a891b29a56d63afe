"""What a reader of a run directory must be told about its recording before its figures:
the run was killed (and recovered), the signals file is damaged, empty, or shorter than
the run the summary describes. ``hil report`` puts these at the head of report.md and on
the console; ``hil recover`` prints :func:`killed_line`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from hil.record.formats import ReadNotes


def killed_line(summary: dict[str, Any]) -> str:
    """One line: the run was killed, when, and what it kept ('' for another run)."""
    if summary.get("ended") != "killed":
        return ""
    k = summary.get("killed") or {}
    last = k.get("last_row_t_s")
    at = f"{last:.3f} s of run" if isinstance(last, (int, float)) else "before its first row"
    return (f"KILLED: the process died (SIGKILL, the OOM killer or a power cut) at {at}, "
            f"last refreshed {k.get('last_refresh_at')}; recovered with {k.get('rows')} rows, "
            "the metrics are of those rows")


def expected_rows(summary: dict[str, Any]) -> int | None:
    """The rows the summary's figures were computed from (None if it does not say)."""
    loop = summary.get("loop") or {}
    for value in (loop.get("rows_logged"), summary.get("ticks")):
        if isinstance(value, int):
            return value
    return None


def no_rows_message(path: Path, notes: ReadNotes) -> str:
    """The one line for a signals file with nothing readable in it."""
    if notes.bad_lines:
        return (f"{path}: no readable rows: {notes.bad_lines} line(s), none a row; the first "
                f"at line {notes.first_bad_line}: {notes.first_bad_why}")
    return f"{path}: no rows (the file has its header only): nothing to plot"


def damage_line(path: Path, notes: ReadNotes) -> str:
    """One line for a file read around bad lines ('' if every line was read)."""
    if not notes.bad_lines:
        return ""
    return (f"{path.name}: {notes.rows} rows read, {notes.bad_lines} unreadable line(s) "
            f"skipped, the first at line {notes.first_bad_line}: {notes.first_bad_why}")


def signals_notices(summary: dict[str, Any], path: Path, notes: ReadNotes) -> list[str]:
    """Every notice about the recording of a run, one line each (none for a sound run)."""
    out = [x for x in (killed_line(summary), damage_line(path, notes)) if x]
    expected = expected_rows(summary)
    if expected is not None and notes.rows < expected:
        out.append(f"{path.name} has {notes.rows} readable rows of the {expected} the "
                   "summary's metrics were computed from: the figures show fewer than the "
                   "metrics describe")
    return out
