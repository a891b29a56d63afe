"""What every signals format provides, as one row of the suffix table (hil.record.formats).

Like python-can's ``can/io/`` (one module per log format, ``MESSAGE_WRITERS`` and
``MESSAGE_READERS`` keyed by suffix): a format is a :class:`SignalFormat`, and nothing
outside the format's own module knows how its files are laid out.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hil.record.rows import Observer, SignalWriter


@dataclass
class ReadNotes:
    """What a tolerant read met: rows read, and lines it could not read (text formats).

    A reader given notes skips an unreadable line and says so here (``hil report`` plots
    what is readable and names the first bad line); without notes it raises.
    """

    rows: int = 0
    bad_lines: int = 0
    first_bad_line: int | None = None  # 1-based line number in the file
    first_bad_why: str = ""

    def bad(self, line_no: int, why: str) -> None:
        self.bad_lines += 1
        if self.first_bad_line is None:
            self.first_bad_line, self.first_bad_why = line_no, why


@dataclass(frozen=True)
class Salvage:
    """What recovering a killed run's signals did (:attr:`SignalFormat.recover`)."""

    rows: int  # whole rows now in the final file
    dropped_bytes: int  # the torn end of the last write (a partial row), removed
    note: str  # one line: what was done


Chunks = Iterator[dict[str, np.ndarray]]


@dataclass(frozen=True)
class SignalFormat:
    """One signals format.

    ``writer(path, observers)`` streams rows during a run; ``chunks(path, chunk_rows,
    columns, notes)`` reads the file back in chunks; ``count_rows(path)``; ``columns(path)``
    the file's column names; ``recover(path)`` makes the final file of a run whose process
    died (a spool converted, a torn last line cut), returning what it did; ``pending(path)``
    the files a killed run of this format leaves besides (or instead of) ``path``.
    ``module``/``extra``: the Python module the format needs and the pyproject extra that
    installs it (None for the standard library).
    """

    suffix: str
    module: str | None
    extra: str | None
    writer: Callable[[Path, Sequence[Observer]], SignalWriter]
    chunks: Callable[[Path, int, Sequence[str] | None, ReadNotes | None], Chunks]
    count_rows: Callable[[Path], int]
    columns: Callable[[Path], list[str]]
    recover: Callable[[Path], Salvage]
    pending: Callable[[Path], list[Path]]
