"""The signals formats, one module each, and the suffix table that names them.

``SIGNAL_FORMATS[suffix]`` is everything the rest of the code needs of a format
(:class:`hil.record.formats.base.SignalFormat`): its writer, chunk reader, row count,
columns, recovery of a killed run, and the extra it needs. Adding a format is one module
and one row here (python-can's ``can/io/`` with ``MESSAGE_WRITERS`` is the pattern).
"""

from __future__ import annotations

from hil.record.formats import csv, mf4, parquet
from hil.record.formats.base import ReadNotes, Salvage, SignalFormat

SIGNAL_FORMATS: dict[str, SignalFormat] = {
    ".csv": csv.FORMAT,
    ".parquet": parquet.FORMAT,
    ".mf4": mf4.FORMAT,
}

__all__ = ["SIGNAL_FORMATS", "ReadNotes", "Salvage", "SignalFormat"]
