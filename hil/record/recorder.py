"""A run directory: traffic.log, signals.csv, events.jsonl, summary.json.

- ``traffic.log``: every frame the plant side sent (marked ``T``) or received (``R``),
  through python-can's writer for the file's suffix (``.log`` = candump -L format that
  can-utils' canplayer reads; ``.asc``, ``.blf``, ``.csv``, ``.mf4`` where its extra is
  installed).
- ``signals.csv`` (or ``.parquet``, ``.mf4``): one row per tick (hil.record.signals_file);
  every row written also goes to the streaming metrics (``observers``).
- ``events.jsonl``: faults, safe-state entries, re-enables, rejected frames (one JSON object
  per line: t_s, tick, kind, detail); the safe-state entries, faults and re-enables are
  also kept (the first :data:`KEEP_EVENTS`) for the summary.

The loop hands frames and rows over cheaply and calls :meth:`Recorder.flush` in its slack
time; :meth:`Recorder.close` writes the rest, on every way out of the run.
"""

from __future__ import annotations

import json
import time
from collections import deque
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import can

from hil.errors import ConfigError
from hil.record.signals_file import Observer, require_module, signal_writer

KEEP_EVENTS = 50  # safe-state entries, faults and re-enables kept for the summary
NOTABLE = ("safe_state", "fault", "reenable", "no_dsp", "crash")


def check_traffic_name(name: str) -> str:
    """``name`` if python-can has a writer for its suffix and that writer's extra is here."""
    from can.io.logger import MESSAGE_WRITERS

    if not name or Path(name).name != name:
        raise ConfigError(f"--traffic must be a file name in the run directory (like "
                          f"traffic.asc), got {name!r}")
    suffixes = [s.lower() for s in Path(name).suffixes]
    suffix = suffixes[-2] if len(suffixes) >= 2 and suffixes[-1] == ".gz" else (
        suffixes[-1] if suffixes else "")
    if suffix not in MESSAGE_WRITERS:
        raise ConfigError(f"--traffic {name}: python-can has no writer for "
                          f"{suffix or '(no suffix)'!r} (known: "
                          f"{', '.join(sorted(MESSAGE_WRITERS))})")
    if suffix == ".mf4":
        require_module("asammdf", "mdf", f"--traffic {name}")
    return name


class Recorder:
    """Streams the recording of one run to ``run_dir``."""

    def __init__(self, run_dir: Path, traffic_name: str = "traffic.log",
                 channel: str = "can0", signals_name: str = "signals.csv",
                 observers: Sequence[Observer] = ()) -> None:
        self.run_dir = Path(run_dir)
        self.run_dir.mkdir(parents=True, exist_ok=True)
        self.signals = signal_writer(self.run_dir / signals_name, observers)
        self.notable_events: list[dict[str, Any]] = []
        self.traffic_path = self.run_dir / traffic_name
        self._traffic = can.Logger(str(self.traffic_path))
        self._frames: deque[can.Message] = deque()
        self._events = open(self.run_dir / "events.jsonl", "w", encoding="utf-8")  # noqa: SIM115
        self.frames_logged = 0
        self.events_logged = 0
        self._closed = False
        # candump's log format wants wall-clock timestamps; the loop works on a
        # monotonic clock, so frames without a timestamp get wall time at hand-over.
        self._wall = time.time
        # every frame is logged on one channel name (candump's and canplayer's interface
        # names are at most 15 characters; a virtual bus's private channel is longer)
        self.channel = channel[:15]

    def frame(self, msg: can.Message) -> None:
        """Keep a frame for the traffic log (stamped now if it has no timestamp)."""
        if not msg.timestamp:
            msg.timestamp = self._wall()
        msg.channel = self.channel
        self._frames.append(msg)

    def sent(self, msg: can.Message) -> None:
        """Keep a frame this side sent (``T`` in candump's log, ``Tx`` in .asc)."""
        msg.is_rx = False
        self.frame(msg)

    def row(self, row: Any) -> None:
        self.signals.append(row)

    def event(self, t_s: float, tick: int, kind: str, detail: str) -> None:
        """Events are rare and precious: written and flushed at once."""
        item = {"t_s": t_s, "tick": tick, "kind": kind, "detail": detail}
        self._events.write(json.dumps(item) + "\n")
        if kind in NOTABLE and len(self.notable_events) < KEEP_EVENTS:
            self.notable_events.append(item)
        self._events.flush()
        self.events_logged += 1

    @property
    def pending(self) -> int:
        return len(self._frames) + self.signals.pending

    def flush(self, max_items: int | None = None) -> None:
        """Write up to ``max_items`` frames and rows that are waiting (O(items))."""
        frames = self._frames
        n = len(frames) if max_items is None else min(max_items, len(frames))
        write = self._traffic.on_message_received
        for _ in range(n):
            write(frames.popleft())
        self.frames_logged += n
        self.signals.flush(max_items)

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        try:
            self.flush()
        finally:
            self._traffic.stop()
            self.signals.close()
            self._events.close()
