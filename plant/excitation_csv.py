"""The table of a hull-motion CSV, read line by line: header, units, numbers, and no more
rows than a run needs.

:func:`read_table` streams the file (gzip or plain, a UTF-8 byte-order mark dropped): one
line decoded at a time, each used column's numbers appended to a compact ``array('d')``
(8 bytes a value, not a Python float in a list), and it stops ``margin_s`` of file time
after ``until_s``. A 10 s run of a one-hour 1 kHz file so reads ~11 s of it, and its memory
does not depend on the file's length (BENCHMARKS.md, "Replay of a long file"). What lies
beyond the rows read is not looked at: see docs/excitation.md for what is checked.

Every problem raises :class:`ExcitationError` (exported by plant.excitation) with one line
naming the file, the line and the problem.
"""

from __future__ import annotations

import gzip
import math
import zlib
from array import array
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import BinaryIO

import numpy as np


class ExcitationError(ValueError):
    """A hull-motion file could not be used; the message names file, line and problem.
    (Raised by the whole reader, plant.excitation, which exports it.)"""


Fail = Callable[[int | None, str], ExcitationError]

# column quantity -> expected unit suffix (the name is "<quantity>_<unit>")
UNITS = {
    "t": "s",
    "pitch_rate": "rad_s", "yaw_rate": "rad_s",
    "pitch_acc": "rad_s2", "yaw_acc": "rad_s2",
    "pitch": "rad", "yaw": "rad",
    "accel_z": "m_s2",
}
_QUANTITIES = sorted(UNITS, key=len, reverse=True)  # longest prefix first
DELIMITERS = {",": "comma", ";": "semicolon", "\t": "tab"}
# file time read past the run's end: interior derivatives, the checks' 50 ms smoothing and
# the resampling at the run's last instants then see the same neighbours as in the whole file
MARGIN_S = 1.0


def column(name: str) -> tuple[str | None, str]:
    """(quantity, unit) of a header name, quantity None when unknown."""
    if name in UNITS:
        return name, ""
    for q in _QUANTITIES:
        if name.startswith(q + "_"):
            return q, name[len(q) + 1:]
    return None, ""


def sniff(header: str) -> str:
    """The delimiter of a header line: the most frequent of comma, semicolon, tab."""
    counts = {d: header.count(d) for d in DELIMITERS}
    best = max(counts, key=lambda d: counts[d])
    return best if counts[best] else ","


@dataclass
class Table:
    """The used columns of a hull-motion file as read (file time, not shifted)."""

    header: list[str]
    header_line: int
    delimiter: str
    use: list[int]
    ignored: list[str]
    columns: dict[str, np.ndarray]  # header name -> values of the rows read
    lines: np.ndarray  # file line number of each row read
    decimal_comma: bool
    gzip: bool
    bom: bool
    whole_file: bool  # False: reading stopped after until_s + margin_s

    @property
    def rows(self) -> int:
        return int(self.lines.size)


def _open(p: Path) -> tuple[BinaryIO, bool]:
    """The file opened for binary reading, gunzipped when it is gzip (by its content)."""
    try:
        with open(p, "rb") as probe:
            gz = probe.read(2) == b"\x1f\x8b"
        # closed by the caller (read_table's with)
        f: BinaryIO = gzip.open(p, "rb") if gz else open(p, "rb")  # noqa: SIM115
    except OSError as e:
        raise ExcitationError(f"{p}: cannot read: {e.strerror or e}") from None
    return f, gz


def _text_lines(p: Path, f: BinaryIO, state: dict[str, bool]) -> Iterator[tuple[int, str]]:
    """(line number, text) of each line, decoded one at a time.

    Numbered as ``str.splitlines`` numbers the whole text (CR, CRLF and LF endings alike): a
    physical line is split further on the other line breaks it holds. ``\\n`` never occurs
    inside a UTF-8 sequence, so decoding line by line is decoding the whole."""
    offset = 0
    lineno = 0
    first = True
    while True:
        try:
            raw = f.readline()
        except (OSError, EOFError, zlib.error) as e:
            raise ExcitationError(f"{p}: cannot read: gzip data is damaged ({e})") from None
        if not raw:
            return
        start = 0
        if first:
            first = False
            if raw[:3] == b"\xef\xbb\xbf":
                state["bom"] = True
                start = 3
        try:
            text = raw[start:].decode("utf-8")
        except UnicodeDecodeError as e:
            at = offset + start + e.start
            raise ExcitationError(
                f"{p}: cannot read: not UTF-8 text (byte {raw[start + e.start]:#04x} at offset "
                f"{at}): export the logger's file as CSV") from None
        offset += len(raw)
        for part in text.splitlines() or [""]:
            lineno += 1
            yield lineno, part


def read_table(p: Path, until_s: float | None = None,
               margin_s: float = MARGIN_S) -> Table:
    """The header and the used columns of ``p``, up to ``until_s`` + ``margin_s`` of file
    time after its first row (the whole file when ``until_s`` is None)."""

    def fail(line: int | None, problem: str) -> ExcitationError:
        return ExcitationError(f"{p}:{line}: {problem}" if line else f"{p}: {problem}")

    f, gz = _open(p)
    state = {"bom": False}
    header: list[str] | None = None
    header_line = 0
    delim = ","
    use: list[int] = []
    ignored: list[str] = []
    values: list[array] = []
    lines = array("q")
    decimal_comma = False
    whole = True
    t_stop = math.inf
    with f:
        for lineno, raw in _text_lines(p, f, state):
            line = raw.strip()
            if not line or line.startswith("#"):
                continue
            if header is None:
                delim = sniff(line)
                header = [c.strip().strip('"').strip() for c in line.split(delim)]
                header_line = lineno
                use, ignored = _columns(header, fail, lineno)
                values = [array("d") for _ in use]
                continue
            cells = line.split(delim)
            if len(cells) != len(header):
                raise fail(lineno, f"{len(cells)} fields, expected {len(header)} "
                                   f"({', '.join(header)})")
            for j, i in enumerate(use):
                v, comma = _number(cells[i], delim, header[i], lineno, fail)
                decimal_comma = decimal_comma or comma
                values[j].append(v)
            lines.append(lineno)
            if len(lines) == 1 and until_s is not None:
                t_stop = values[0][0] + until_s + margin_s
            elif values[0][-1] > t_stop:
                whole = False
                break
    if header is None:
        raise fail(None, "empty file (no header)")
    cols = {header[i]: np.frombuffer(values[j], dtype=float) for j, i in enumerate(use)}
    return Table(header, header_line, delim, use, ignored, cols,
                 np.frombuffer(lines, dtype=np.int64), decimal_comma, gz, state["bom"], whole)


def _columns(header: list[str], fail: Fail, lineno: int) -> tuple[list[int], list[str]]:
    """Indices of the known columns and names of the ignored ones; refuses duplicates,
    wrong units and a missing t_s or pitch."""
    use: list[int] = []
    ignored: list[str] = []
    seen: set[str] = set()
    for i, name in enumerate(header):
        if name in seen:
            raise fail(lineno, f"duplicate column {name!r}")
        seen.add(name)
        q, unit = column(name)
        if q is None:
            ignored.append(name)
            continue
        if unit != UNITS[q]:
            raise fail(lineno, f"wrong unit: {q} in {unit or 'nothing'}, "
                               f"expected {UNITS[q]} (column {name!r})")
        use.append(i)
    for alts in (("t_s",), ("pitch_rad", "pitch_rate_rad_s")):
        if not any(a in header for a in alts):
            known = ", ".join(f"{k}_{v}" for k, v in UNITS.items())
            raise fail(lineno, f"missing column: {' or '.join(alts)} (columns "
                               f"found: {', '.join(header)}; known: {known})")
    # t_s first, so the reader can stop on it
    t = header.index("t_s")
    use.remove(t)
    return [t, *use], ignored


def _number(raw: str, delim: str, name: str, lineno: int, fail: Fail) -> tuple[float, bool]:
    """The finite float of one cell, and whether it was written with a decimal comma."""
    cell = raw.strip().strip('"')
    try:
        v = float(cell)
        comma = False
    except ValueError:
        v, comma = math.nan, False
        if delim != "," and cell.count(",") == 1:
            try:
                v, comma = float(cell.replace(",", ".")), True
            except ValueError:
                pass
        if v != v:
            raise fail(lineno, f"not a number in column {name!r}: "
                               f"{cell or '(empty)'!r}") from None
    if not math.isfinite(v):
        raise fail(lineno, f"{cell} in column {name!r} (values must be finite)")
    return v, comma
