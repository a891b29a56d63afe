"""summary.json while a run lasts: written before tick 0 with ``"ended": "running"``, then
refreshed in the loop's slack at most every :data:`REFRESH_EVERY_S` of run.

The running summary is the head every summary has (mode, labels, preset, scenario, rate,
duration, window, step, excitation; hil.run.summary.run_summary) plus ``running``: the
process (pid, host), when it started and was last refreshed (wall time), and how far it had
got (ticks, the run time they make, rows handed to the signals file). A run that ends in any
way its process sees replaces it with the final summary; a process killed outright (SIGKILL,
the OOM killer, a power cut) leaves it, and ``hil recover`` (hil.run.recover) turns the
directory into a normal run from it and the rows on disk.

Written atomically (hil.record.jsonio.write_json: a temporary file, then a rename), so a
reader never sees half a file; one refresh measured ~0.1 ms here (the loop asks for slack
well beyond that before it refreshes, hil.loop.plant_side).
"""

from __future__ import annotations

import os
import socket
import time
from collections.abc import Callable
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

from hil.config.preset import Preset
from hil.config.scenarios import Scenario
from hil.record.jsonio import write_json
from hil.run.summary import run_summary

REFRESH_EVERY_S = 0.5  # of run time between refreshes, at most this often


def wall_text(unix_s: float) -> str:
    """A wall time as ISO 8601, UTC, to the millisecond."""
    return datetime.fromtimestamp(unix_s, timezone.utc).isoformat(timespec="milliseconds")


class RunningSummary:
    """The summary.json of a run in progress.

    Parameters
    ----------
    path : summary.json of the run directory.
    head : what the final summary will also say (preset, scenario, labels, ...).
    dt_s : the tick, so that refreshes are counted in ticks (one integer compare per tick).
    wall : the wall clock, unix seconds (injectable for tests).
    """

    def __init__(self, path: Path, head: dict[str, Any], dt_s: float,
                 wall: Callable[[], float] = time.time,
                 every_s: float = REFRESH_EVERY_S) -> None:
        self.path = Path(path)
        self.head = head
        self.dt_s = dt_s
        self.every_ticks = max(1, round(every_s / dt_s))
        self.next_tick = 0  # the first tick at which a refresh is due
        self._wall = wall
        self._started = wall()
        self.refreshes = 0

    def due(self, ticks: int) -> bool:
        return ticks >= self.next_tick

    def refresh(self, ticks: int, rows_written: int) -> None:
        """Write summary.json with ``ticks`` made and ``rows_written`` to the signals file."""
        now = self._wall()
        self.next_tick = ticks + self.every_ticks
        self.refreshes += 1
        write_json(self.path, {**self.head, "running": {
            "pid": os.getpid(),
            "host": socket.gethostname(),
            "started_at": wall_text(self._started),
            "refreshed_at": wall_text(now),
            "refreshed_unix_s": now,
            "ticks": ticks,
            "t_s": ticks * self.dt_s,
            "rows_written": rows_written,
            "refresh_every_s": self.every_ticks * self.dt_s,
        }, "ended": "running"})


    def crashed(self, ticks: int, exc: BaseException, **sections: Any) -> None:
        """The run ended on an exception its process caught: summary.json says so
        (``"ended": "fault"``, ``"cause"`` kind ``crash``) instead of "running"."""
        write_json(self.path, {**self.head, **sections, "ticks": ticks, "cause": {
            "kind": "crash", "t_s": ticks * self.dt_s,
            "detail": f"{type(exc).__name__}: {exc}"}, "ended": "fault", "exit_code": 1})


def running_summary(preset: Preset, scenario: Scenario, out_dir: Path, *, mode: str,
                    labels: dict[str, Any], signals_name: str,
                    **sections: Any) -> RunningSummary:
    """The running summary of a run, written once at once (tick 0, nothing recorded)."""
    head = run_summary(preset, scenario, mode=mode, labels=labels,
                       metrics={"az": None, "el": None}, plant={}, ended="running",
                       signals_file=signals_name,
                       ticks_planned=int(round(scenario.duration_s / preset.dt_s)), **sections)
    head.pop("ended")
    running = RunningSummary(Path(out_dir) / "summary.json", head, preset.dt_s)
    running.refresh(0, 0)
    return running
