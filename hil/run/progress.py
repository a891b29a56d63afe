"""summary.json while a run lasts: written before tick 0 with ``"ended": "running"``, then
refreshed in the loop's slack at most every :data:`REFRESH_EVERY_S` of run.

The running summary is the head every summary has (mode, labels, preset, scenario, rate,
duration, window, step, excitation; hil.run.summary.run_summary) plus ``running``: the
process (pid, host), when it started and was last refreshed (wall time), and how far it had
got (ticks, the run time they make, rows handed to the signals file). A run that ends in any
way its process sees replaces it with the final summary; a process killed outright (SIGKILL,
the OOM killer, a power cut) leaves it, and ``hil recover`` (hil.run.recover) turns the
directory into a normal run from it and the rows on disk.

Written atomically (hil.record.jsonio.write_text_atomic: a temporary file, then a rename),
so a reader never sees half a file. The head is serialised once; a refresh formats only the
``running`` part. On the bridge (``background``) the file is written by a thread of its own,
as ros2_control's realtime_tools RealtimePublisher does: the loop offers the newest text
without ever waiting (a lock tried, not waited for) and goes on. Measured on this loaded
2-core VM, a refresh's create + rename took 6-12 ms of wall (1.3 ms of CPU) in the loop's
thread, when the same write alone takes ~0.1 ms: the process blocks in the rename and
waits for the CPU again, which a 1 ms period cannot afford.
"""

from __future__ import annotations

import json
import os
import socket
import threading
import time
from collections.abc import Callable
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

from hil.config.preset import Preset
from hil.config.scenarios import Scenario
from hil.record.jsonio import json_text, write_json, write_text_atomic
from hil.run.summary import run_summary

REFRESH_EVERY_S = 0.5  # of run time between refreshes, at most this often


def wall_text(unix_s: float) -> str:
    """A wall time as ISO 8601, UTC, to the millisecond."""
    return datetime.fromtimestamp(unix_s, timezone.utc).isoformat(timespec="milliseconds")


class _Writer(threading.Thread):
    """Writes the newest text it was offered to ``path``; the offering side never waits."""

    def __init__(self, path: Path) -> None:
        super().__init__(name="summary-writer", daemon=True)
        self.path = path
        self._cv = threading.Condition()
        self._text: str | None = None
        self._closing = False
        self.dropped = 0  # offers not taken (the lock was busy): the next one will be
        self.error: str | None = None

    def offer(self, text: str) -> None:
        if not self._cv.acquire(blocking=False):
            self.dropped += 1
            return
        try:
            self._text = text
            self._cv.notify()
        finally:
            self._cv.release()

    def run(self) -> None:
        while True:
            with self._cv:
                while self._text is None and not self._closing:
                    self._cv.wait()
                text, self._text = self._text, None
            if text is None:
                return
            try:
                write_text_atomic(self.path, text)
            except OSError as exc:  # a full disk: the run goes on, its final summary says
                self.error = f"{type(exc).__name__}: {exc}"

    def close(self) -> None:
        """Write what was last offered, then stop (before the final summary is written)."""
        with self._cv:
            self._closing = True
            self._cv.notify()
        self.join(timeout=10.0)


class RunningSummary:
    """The summary.json of a run in progress.

    Parameters
    ----------
    path : summary.json of the run directory.
    head : what the final summary will also say (preset, scenario, labels, ...).
    dt_s : the tick, so that refreshes are counted in ticks (one integer compare per tick).
    wall : the wall clock, unix seconds (injectable for tests).
    background : write from a thread of its own (the bridge); :meth:`close` before the
        final summary.
    """

    def __init__(self, path: Path, head: dict[str, Any], dt_s: float,
                 wall: Callable[[], float] = time.time,
                 every_s: float = REFRESH_EVERY_S, background: bool = False) -> None:
        self.path = Path(path)
        self.head = head
        self._head_text = json_text(head).rstrip()[:-1].rstrip()  # without its closing brace
        self._writer = _Writer(self.path) if background else None
        if self._writer is not None:
            self._writer.start()
        self.dt_s = dt_s
        self.every_ticks = max(1, round(every_s / dt_s))
        self.next_tick = 0  # the first tick at which a refresh is due
        self._wall = wall
        self._started = wall()
        self._process = (f'"pid": {os.getpid()}, "host": {json.dumps(socket.gethostname())}, '
                         f'"started_at": "{wall_text(self._started)}"')  # the same each time
        self.refreshes = 0

    def due(self, ticks: int) -> bool:
        return ticks >= self.next_tick

    def refresh(self, ticks: int, rows_written: int) -> None:
        """Write summary.json with ``ticks`` made and ``rows_written`` to the signals file."""
        now = self._wall()
        self.next_tick = ticks + self.every_ticks
        self.refreshes += 1
        running = (f'{{{self._process}, "refreshed_at": "{wall_text(now)}", '
                   f'"refreshed_unix_s": {now!r}, "ticks": {int(ticks)}, '
                   f'"t_s": {ticks * self.dt_s!r}, "rows_written": {int(rows_written)}, '
                   f'"refresh_every_s": {self.every_ticks * self.dt_s!r}}}')
        text = f'{self._head_text},\n  "running": {running},\n  "ended": "running"\n}}\n'
        if self._writer is not None and ticks > 0:
            self._writer.offer(text)
        else:  # the first one is on disk before tick 0 whatever the mode
            write_text_atomic(self.path, text)

    def close(self) -> None:
        """Stop the writer thread (its last offer written): the final summary comes next."""
        if self._writer is not None:
            self._writer.close()


    def crashed(self, ticks: int, exc: BaseException, **sections: Any) -> None:
        """The run ended on an exception its process caught: summary.json says so in the
        one vocabulary (hil.run.outcome: ``"ended": "fault"`` with cause kind ``crash``, or
        config / bus for those errors) instead of "running"."""
        from hil.run.outcome import crash_cause, exit_code_of, plant_outcome

        ended, found = plant_outcome(None, [], crash_cause(exc, ticks * self.dt_s))
        write_json(self.path, {**self.head, **sections, "ticks": ticks, "cause": found,
                               "ended": ended, "exit_code": exit_code_of(ended)})


def running_summary(preset: Preset, scenario: Scenario, out_dir: Path, *, mode: str,
                    labels: dict[str, Any], signals_name: str, background: bool = False,
                    **sections: Any) -> RunningSummary:
    """The running summary of a run, written once at once (tick 0, nothing recorded)."""
    head = run_summary(preset, scenario, mode=mode, labels=labels,
                       metrics={"az": None, "el": None}, plant={}, ended="running",
                       signals_file=signals_name,
                       ticks_planned=int(round(scenario.duration_s / preset.dt_s)), **sections)
    head.pop("ended")
    running = RunningSummary(Path(out_dir) / "summary.json", head, preset.dt_s,
                             background=background)
    running.refresh(0, 0)
    return running
