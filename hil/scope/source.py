"""Reading a run directory while it is written: the scope's only contact with a run.

The scope never talks to the loop; it reads the files the recorder writes, so it costs the
loop nothing but the page cache. Everything the scope reads goes through this module (one
place to point at the spool readers of hil/record/formats/ when they land):

- the signals file: ``signals*.csv`` is tailed by byte offset, whole lines only (a line the
  recorder is half-way through writing waits for the next poll); ``.parquet`` / ``.mf4``
  are read once, through hil.record.signals_file's public readers, when the run has ended
  (summary.json says so): their live view comes with the spool reader;
- ``events.jsonl``: tailed the same way; a line that is not a JSON object is counted and
  logged, never fatal;
- ``summary.json``: re-read when it changes; a file caught half-written keeps the last good
  one.
"""

from __future__ import annotations

import json
import logging
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from hil.record.signals_file import find_signals, iter_signals

log = logging.getLogger(__name__)

MAX_READ_BYTES = 8 << 20  # per poll: a finished run of hours is caught up in steps
COLUMNAR_CHUNK_ROWS = 1 << 16


@dataclass
class Tail:
    """The complete lines appended to a file since the last call (by byte offset)."""

    path: Path
    offset: int = 0

    def read(self, max_bytes: int = MAX_READ_BYTES) -> list[bytes]:
        try:
            with open(self.path, "rb") as fh:
                fh.seek(self.offset)
                data = fh.read(max_bytes)
        except FileNotFoundError:
            return []
        end = data.rfind(b"\n")
        if end < 0:
            return []
        self.offset += end + 1
        return [ln for ln in data[: end + 1].split(b"\n") if ln.strip()]


@dataclass
class Rows:
    """New rows of the signals file: ``columns`` names, ``data`` shaped (rows, columns)."""

    columns: tuple[str, ...]
    data: np.ndarray


@dataclass
class RunSource:
    """What the scope knows of one run directory, advanced by :meth:`poll`."""

    run_dir: Path
    signals_path: Path | None = None
    columns: tuple[str, ...] = ()
    summary: dict[str, Any] = field(default_factory=dict)
    events: list[dict[str, Any]] = field(default_factory=list)
    bad_lines: int = 0  # signals or events lines that could not be parsed (logged)
    note: str = ""  # why nothing shows yet (no signals file, a format read at the end)
    _signals_tail: Tail | None = None
    _events_tail: Tail | None = None
    _summary_stamp: tuple[int, int] = (-1, -1)
    _columnar_done: bool = False
    _columnar: Iterator[dict[str, np.ndarray]] | None = None

    @property
    def ended(self) -> str:
        """summary.json's ``ended`` ("running" while the summary is refreshed live; "" while
        there is no summary yet, as on a run that writes it only at its end)."""
        return str(self.summary.get("ended") or "")

    @property
    def finished(self) -> bool:
        return self.ended not in ("", "running")

    def poll(self) -> tuple[Rows | None, list[dict[str, Any]]]:
        """The rows and events written since the last poll."""
        self._read_summary()
        new_events = self._read_events()
        if self.signals_path is None:
            name = self.summary.get("signals_file") or (
                self.summary.get("loop") or {}).get("signals_file")
            self.signals_path = find_signals(self.run_dir, name)
            if self.signals_path is None:
                self.note = "waiting for a signals file"
                return None, new_events
            self.note = ""
        if self.signals_path.suffix.lower() == ".csv":
            return self._read_csv(), new_events
        return self._read_columnar(), new_events

    # ------------------------------------------------------------------------ summary
    def _read_summary(self) -> None:
        path = self.run_dir / "summary.json"
        try:
            st = path.stat()
        except FileNotFoundError:
            return
        stamp = (st.st_mtime_ns, st.st_size)  # a coarse clock can give two writes one mtime
        if stamp == self._summary_stamp:
            return
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            return  # caught half-written: the next poll reads it whole
        if isinstance(data, dict):
            self.summary = data
            self._summary_stamp = stamp

    # ------------------------------------------------------------------------ events
    def _read_events(self) -> list[dict[str, Any]]:
        if self._events_tail is None:
            self._events_tail = Tail(self.run_dir / "events.jsonl")
        new: list[dict[str, Any]] = []
        for line in self._events_tail.read():
            try:
                item = json.loads(line)
                t_s = float(item["t_s"])
                new.append({"t_s": t_s, "tick": int(item.get("tick", -1)),
                            "kind": str(item.get("kind", "?")),
                            "detail": str(item.get("detail", ""))})
            except (ValueError, TypeError, KeyError, AttributeError):
                self.bad_lines += 1
                log.warning("%s: events.jsonl: skipped a line that is not an event: %.80r",
                            self.run_dir, line)
        self.events.extend(new)
        return new

    # ------------------------------------------------------------------------ signals
    def _read_csv(self) -> Rows | None:
        assert self.signals_path is not None
        if self._signals_tail is None:
            tail = Tail(self.signals_path)
            lines = tail.read(max_bytes=1 << 16)
            if not lines:
                return None  # not even the header yet
            self.columns = tuple(lines[0].decode("utf-8").strip().split(","))
            tail.offset = len(lines[0]) + 1
            self._signals_tail = tail
        lines = self._signals_tail.read()
        if not lines:
            return None
        width = len(self.columns)
        try:
            data = np.array([ln.split(b",") for ln in lines], dtype=float)
            if data.ndim != 2 or data.shape[1] != width:
                raise ValueError("ragged")
        except ValueError:
            data = self._parse_lines_one_by_one(lines, width)
        return Rows(self.columns, data) if len(data) else None

    def _parse_lines_one_by_one(self, lines: list[bytes], width: int) -> np.ndarray:
        good = []
        for ln in lines:
            try:
                row = [float(x) for x in ln.split(b",")]
            except ValueError:
                row = []
            if len(row) == width:
                good.append(row)
            else:
                self.bad_lines += 1
                log.warning("%s: skipped a line that is not a row of %d numbers: %.80r",
                            self.signals_path, width, ln)
        return np.array(good, dtype=float).reshape(-1, width)

    def _read_columnar(self) -> Rows | None:
        """One chunk per poll (memory flat, the server answering between chunks)."""
        assert self.signals_path is not None
        if self._columnar_done:
            return None
        if not self.finished:
            self.note = (f"{self.signals_path.name}: shown when the run ends (the live view "
                         f"of .parquet/.mf4 comes with the spool reader); .csv is live")
            return None
        if self._columnar is None:
            self._columnar = iter_signals(self.signals_path, chunk_rows=COLUMNAR_CHUNK_ROWS)
            self.note = ""
        chunk = next(self._columnar, None)
        if chunk is None:
            self._columnar_done = True
            return None
        self.columns = tuple(chunk)
        return Rows(self.columns, np.column_stack([chunk[n] for n in self.columns]))
