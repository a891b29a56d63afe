"""signals.csv: a header line, then one line per row in ``%.17g`` (every double round-trips).

Text, ~0.4 MB/s at 1 kHz, no extra needed. The writer hands its lines to the OS at least
every :data:`hil.record.rows.DURABLE_EVERY_S` of run, so a process killed at any moment
leaves every row but the last fraction of a second, and perhaps a torn last line, which
:func:`recover` cuts. The reader checks every line (its width, its numbers, its end of
line): a damaged file is either refused with the line number and why, or, given
:class:`ReadNotes`, read around the bad lines, which the notes name.
"""

from __future__ import annotations

import itertools
import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from hil.errors import ConfigError
from hil.record.formats.base import Chunks, ReadNotes, Salvage, SignalFormat
from hil.record.rows import COLUMNS, Observer, SignalWriter


class CsvSignalWriter(SignalWriter):
    """signals.csv: a header line, then ``%.17g`` (round-trips every double exactly)."""

    def __init__(self, path: Path, observers: Sequence[Observer] = ()) -> None:
        super().__init__(path, observers)
        self._file = open(self.path, "w", encoding="utf-8", newline="")  # noqa: SIM115
        self._file.write(",".join(COLUMNS) + "\n")
        self._file.flush()  # a run killed before its first row still has its header
        self._fmt = ",".join(["%.17g"] * len(COLUMNS)) + "\n"

    def _write(self, rows: list[Sequence[float]]) -> None:
        fmt = self._fmt
        self._file.write("".join([fmt % tuple(row) for row in rows]))

    def _sync(self) -> None:
        self._file.flush()

    def _finish(self) -> None:
        self._file.flush()
        self._file.close()


def columns(path: Path) -> list[str]:
    """The header's column names ([] for an empty file)."""
    with open(path, encoding="utf-8", errors="replace", newline="") as fh:
        line = fh.readline()
    return line.strip().split(",") if line.strip() else []


def _line_fault(line: str, width: int, use: list[int], header: list[str]) -> str:
    """Why ``line`` is not a row ('' if it is one)."""
    if not line.endswith("\n"):
        return "cut short (no end of line: the file ends inside this line)"
    parts = line.rstrip("\r\n").split(",")
    if len(parts) != width:
        return f"{len(parts)} values, expected {width}"
    for i in use:
        try:
            float(parts[i])
        except ValueError:
            text = parts[i] if len(parts[i]) <= 20 else parts[i][:20] + "..."
            return f"column {header[i]}: {text!r} is not a number"
    return ""


def iter_chunks(path: Path, chunk_rows: int, names: Sequence[str] | None,
                notes: ReadNotes | None) -> Chunks:
    """The file in chunks of at most ``chunk_rows`` rows; a bad line raises
    :class:`ConfigError` naming it, or with ``notes`` is skipped and noted there."""
    with open(path, encoding="utf-8", errors="replace", newline="") as fh:
        first = fh.readline()
        header = first.strip().split(",") if first.strip() else []
        if not header:
            raise ConfigError(f"{path}: empty file (no header line)")
        want = list(names) if names is not None else header
        missing = [n for n in want if n not in header]
        if missing:
            raise ConfigError(f"{path}: no column {missing[0]!r}")
        use = [header.index(n) for n in want]
        width = len(header)
        line_no = 1
        while True:
            raw = list(itertools.islice(fh, chunk_rows))
            if not raw:
                return
            start, line_no = line_no + 1, line_no + len(raw)
            lines = [ln for ln in raw if ln.strip()]
            good = all(ln.count(",") == width - 1 for ln in lines) and raw[-1].endswith("\n")
            data = None
            if good and lines:
                try:
                    data = np.loadtxt(lines, delimiter=",", usecols=use, ndmin=2, dtype=float)
                except ValueError:
                    data = None
            if data is None and lines:
                kept = []
                for offset, ln in enumerate(raw):
                    if not ln.strip():
                        continue
                    why = _line_fault(ln, width, use, header)
                    if not why:
                        kept.append(ln)
                        continue
                    if notes is None:
                        raise ConfigError(f"{path}: line {start + offset}: {why}")
                    notes.bad(start + offset, why)
                data = (np.loadtxt(kept, delimiter=",", usecols=use, ndmin=2, dtype=float)
                        if kept else np.zeros((0, len(use))))
            if data is None or not len(data):
                continue
            if notes is not None:
                notes.rows += len(data)
            yield {n: data[:, i] for i, n in enumerate(want)}


def count_rows(path: Path) -> int:
    """Complete lines after the header (a torn last line does not count)."""
    with open(path, "rb") as fh:
        n = sum(chunk.count(b"\n") for chunk in iter(lambda: fh.read(1 << 20), b""))
    return max(0, n - 1)


def cut_torn_line(path: Path) -> int:
    """Cut a text file after its last end of line (a process killed inside a write leaves
    the start of a line); returns the bytes cut."""
    size = path.stat().st_size
    with open(path, "rb+") as fh:
        pos, block = size, 1 << 16
        end = -1
        while pos > 0 and end < 0:
            lo = max(0, pos - block)
            fh.seek(lo)
            i = fh.read(pos - lo).rfind(b"\n")
            end = lo + i if i >= 0 else -1
            pos = lo
        if end + 1 < size:
            fh.truncate(end + 1)
            os.fsync(fh.fileno())
    return size - (end + 1)


def recover(path: Path) -> Salvage:
    """Cut a torn last line (the process died inside a write); a file killed before its
    header reached the disk gets the header."""
    size = path.stat().st_size if path.exists() else 0
    dropped = cut_torn_line(path) if size else 0
    if size == dropped:  # not even the header is whole
        path.write_text(",".join(COLUMNS) + "\n", encoding="utf-8")
        return Salvage(0, dropped, f"{path.name}: no whole line, header written")
    rows = count_rows(path)
    note = (f"{path.name}: {rows} rows" + (f", a torn last line of {dropped} bytes cut"
                                           if dropped else ""))
    return Salvage(rows, dropped, note)


FORMAT = SignalFormat(
    suffix=".csv", module=None, extra=None, writer=CsvSignalWriter, chunks=iter_chunks,
    count_rows=count_rows, columns=columns, recover=recover, pending=lambda path: [],
)
