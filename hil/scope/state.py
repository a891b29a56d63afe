"""What the scope holds of a run: the last rows (the scrolling window) and the whole run
as an envelope, fed by :class:`hil.scope.source.RunSource` once per poll for every page.

Memory is flat whatever the run's length: the window is at most ``window_rows`` rows, and
the whole run is kept as the min and max of each column per bucket of rows; when the
buckets pass :data:`MAX_BUCKETS` neighbours are merged in pairs (a spike of one tick still
shows, as in ``hil report``'s figures).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from hil.scope.source import Rows, RunSource

MAX_BUCKETS = 4000
MAX_EVENTS = 5000  # marks kept for the page (events.jsonl keeps them all)


class Envelope:
    """Min and max of every column per bucket of ``bucket_rows`` rows, over the whole run.

    Bucket j holds rows [j*bucket_rows, (j+1)*bucket_rows); merging pairs keeps that, and an
    odd last bucket becomes the first half of an open bucket that the next rows complete.
    """

    def __init__(self, width: int) -> None:
        self.bucket_rows = 1
        self.t_s = np.zeros(0)
        self.lo = np.zeros((0, width))
        self.hi = np.zeros((0, width))
        self._partial: np.ndarray = np.zeros((0, width))  # rows of the open bucket
        self._open: tuple[float, np.ndarray, np.ndarray, int] | None = None  # its merged part
        self.t_col = 0

    def add(self, data: np.ndarray, t_col: int) -> None:
        self.t_col = t_col
        while self._open is not None and len(data):
            t0, lo0, hi0, have = self._open
            need = self.bucket_rows - have - len(self._partial)
            self._partial = np.concatenate([self._partial, data[:need]])
            data = data[need:]
            if have + len(self._partial) < self.bucket_rows:
                return
            rows, self._partial, self._open = self._partial, self._partial[:0], None
            self._append(np.array([t0]), np.fmin(lo0, _nanmin(rows[None])),
                         np.fmax(hi0, _nanmax(rows[None])))
        if self._open is not None:
            return
        rows = np.concatenate([self._partial, data]) if len(self._partial) else data
        n = (len(rows) // self.bucket_rows) * self.bucket_rows
        self._partial = rows[n:]
        if n:
            blocks = rows[:n].reshape(-1, self.bucket_rows, rows.shape[1])
            self._append(blocks[:, 0, t_col], _nanmin(blocks), _nanmax(blocks))

    def _append(self, t_s: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> None:
        self.t_s = np.concatenate([self.t_s, t_s])
        self.lo = np.concatenate([self.lo, lo])
        self.hi = np.concatenate([self.hi, hi])
        while len(self.t_s) > MAX_BUCKETS:
            self._halve()

    def _halve(self) -> None:
        m = (len(self.t_s) // 2) * 2
        if m < len(self.t_s):  # the odd last bucket (and the rows after it, still in
            # _partial) are the first part of an open bucket of the new size
            self._open = (float(self.t_s[m]), self.lo[m], self.hi[m], self.bucket_rows)
        self.t_s = self.t_s[:m:2]
        self.lo = np.fmin(self.lo[:m:2], self.lo[1:m:2])
        self.hi = np.fmax(self.hi[:m:2], self.hi[1:m:2])
        self.bucket_rows *= 2

    def trace(self) -> tuple[np.ndarray, np.ndarray]:
        """(t_s, values): min then max of each bucket in turn, then the open bucket's (its
        merged part as min and max, its rows as they are)."""
        if self.bucket_rows == 1:  # a bucket is a row: the rows as they are
            t, vals = self.t_s, self.lo
        else:
            t = np.repeat(self.t_s, 2)
            vals = np.stack([self.lo, self.hi], axis=1).reshape(-1, self.lo.shape[1])
        extra = []
        if self._open is not None:
            t0, lo0, hi0, _ = self._open
            t = np.concatenate([t, [t0, t0]])
            extra.append(np.stack([lo0, hi0]))
        if len(self._partial):
            t = np.concatenate([t, self._partial[:, self.t_col]])
            extra.append(self._partial)
        return t, (np.concatenate([vals, *extra]) if extra else vals)


def _nanmin(blocks: np.ndarray) -> np.ndarray:
    return np.fmin.reduce(blocks, axis=1)


def _nanmax(blocks: np.ndarray) -> np.ndarray:
    return np.fmax.reduce(blocks, axis=1)


class ScopeState:
    """The run as every page of one ``hil scope`` server sees it.

    ``rows_total`` counts the rows read so far; a page keeps a cursor into that count and
    asks :meth:`rows_since` for what it has not streamed yet.
    """

    def __init__(self, run_dir: Path, window_s: float,
                 source_factory: Callable[[Path], RunSource] = RunSource) -> None:
        self.run_dir = Path(run_dir)
        self.window_s = window_s
        self.source = source_factory(self.run_dir)
        self.columns: tuple[str, ...] = ()
        self.window = np.zeros((0, 0))
        self.window_rows = 0
        self.rows_total = 0
        self.dt_s = math.nan
        self.envelope: Envelope | None = None
        self.events: list[dict[str, Any]] = []  # the last MAX_EVENTS
        self.events_total = 0

    def poll(self) -> int:
        """Read what the run wrote since the last poll; the number of new rows."""
        rows, events = self.source.poll()
        self.events = (self.events + events)[-MAX_EVENTS:]
        self.events_total += len(events)
        if rows is None or not len(rows.data):
            return 0
        self._take(rows)
        return len(rows.data)

    def _take(self, rows: Rows) -> None:
        if not self.columns:
            self.columns = rows.columns
            self.window = np.zeros((0, len(rows.columns)))
            self.envelope = Envelope(len(rows.columns))
        data = rows.data
        t = self.columns.index("t_s")
        if math.isnan(self.dt_s):
            times = np.concatenate([self.window[:, t], data[:, t]])
            if len(times) >= 2 and times[1] > times[0]:
                self.dt_s = float(times[1] - times[0])
                self.window_rows = max(2, math.ceil(self.window_s / self.dt_s))
        assert self.envelope is not None
        self.envelope.add(data, t)
        keep = self.window_rows or 2
        self.window = np.concatenate([self.window, data])[-keep:]
        self.rows_total += len(data)

    def rows_since(self, cursor: int) -> tuple[np.ndarray, bool]:
        """Rows read after the ``cursor``-th, and whether they are contiguous with it (False:
        the page fell behind the window and must be given the whole window anew)."""
        new = self.rows_total - cursor
        if new <= 0:
            return self.window[:0], True
        if new > len(self.window):
            return self.window, False
        return self.window[-new:], True

    def column_data(self, values: np.ndarray) -> dict[str, np.ndarray]:
        """Rows as a ColumnDataSource's dict (one list per column)."""
        return {name: values[:, i] for i, name in enumerate(self.columns)}

    @property
    def rate_hz(self) -> float:
        return 1.0 / self.dt_s if self.dt_s > 0 else math.nan
