"""The raw spool behind the compressed formats (Parquet, MDF 4).

During the run the rows go to a spool beside the file (``.NAME.spool``): the float64 values
of each row, appended whole rows at a time and handed to the OS (unbuffered) every
:data:`SPOOL_VALUES` values and at least every :data:`hil.record.rows.DURABLE_EVERY_S` of
run. Per row that is one ``array.extend``: no encoding, no compression, nothing that could
take a tick's slack. :meth:`SpoolWriter.close` (on every way out of a run) converts the
spool into the format in chunks of :data:`CHUNK_ROWS` rows and removes it, so memory stays
flat whatever the run's length.

A process killed mid-run leaves the spool; :func:`recover` converts it like ``close``
would, keeping every whole row (a write torn by the kill leaves at most a partial last
row, which is dropped). Read by hand: ``numpy.fromfile(spool)``, cut to a multiple of
``len(COLUMNS)``, ``.reshape(-1, len(COLUMNS))``.
"""

from __future__ import annotations

import array
import os
from collections.abc import Callable, Iterable, Iterator, Sequence
from pathlib import Path

import numpy as np

from hil.record.formats.base import Salvage
from hil.record.rows import COLUMNS, Observer, SignalWriter

SPOOL_VALUES = 1 << 13  # float64 values buffered before each write to the spool (64 KiB)
CHUNK_ROWS = 1 << 16  # rows per Parquet row group / MDF extend when converting
ROW_BYTES = 8 * len(COLUMNS)
UNITS = (("_rad_s", "rad/s"), ("_rad", "rad"), ("_nm", "N*m"), ("_us", "us"), ("_s", "s"),
         ("_ticks", "ticks"))

Convert = Callable[[Iterable[np.ndarray], Path], None]


def unit_of(name: str) -> str:
    """The unit a column's name carries (``q_az_rad`` -> ``rad``), '' if none."""
    for suffix, unit in UNITS:
        if name.endswith(suffix):
            return unit
    return ""


def spool_path(path: Path) -> Path:
    """Where the rows of ``path`` wait while the run lasts."""
    path = Path(path)
    return path.with_name(f".{path.name}.spool")


class SpoolWriter(SignalWriter):
    """Rows to a raw spool while the run lasts; ``convert``-ed to the format at close."""

    def __init__(self, path: Path, observers: Sequence[Observer] = (), *,
                 convert: Convert) -> None:
        super().__init__(path, observers)
        self.spool_path = spool_path(self.path)
        self._convert = convert
        self._spool = open(self.spool_path, "wb", buffering=0)  # noqa: SIM115
        self._buf = array.array("d")

    def _write(self, rows: list[Sequence[float]]) -> None:
        buf = self._buf
        for row in rows:
            buf.extend(row)
        if len(buf) >= SPOOL_VALUES:
            self._spill()

    def _spill(self) -> None:
        """The buffer (whole rows) to the OS, all of it (a raw file may write less)."""
        if not self._buf:
            return
        data = memoryview(self._buf).cast("B")
        while data:
            n = self._spool.write(data)
            data = data[n or 0:]
        self._buf = array.array("d")

    def _sync(self) -> None:
        self._spill()

    def _finish(self) -> None:
        try:
            self._spill()
        finally:
            self._spool.close()
        self._convert(spool_blocks(self.spool_path), self.path)
        os.remove(self.spool_path)


def spool_blocks(spool: Path, rows: int | None = None) -> Iterator[np.ndarray]:
    """The spool's first ``rows`` rows (default: every whole row) as (rows, columns)
    arrays of at most CHUNK_ROWS rows."""
    width = len(COLUMNS)
    left = os.path.getsize(spool) // ROW_BYTES if rows is None else rows
    with open(spool, "rb") as fh:
        while left > 0:
            n = min(CHUNK_ROWS, left)
            data = np.fromfile(fh, dtype=np.float64, count=n * width)
            if data.size < n * width:
                return
            left -= n
            yield data.reshape(-1, width)


def recover(path: Path, convert: Convert, count_rows: Callable[[Path], int]) -> Salvage:
    """The final file of a killed run from its spool (every whole row); a run whose
    spool was already converted (killed after the conversion) is left as it is."""
    spool = spool_path(path)
    if not spool.exists():
        if path.exists():
            return Salvage(count_rows(path), 0, f"{path.name}: already converted")
        convert(iter(()), path)
        return Salvage(0, 0, f"{path.name}: no rows recorded (no spool), empty file written")
    size = os.path.getsize(spool)
    rows, dropped = size // ROW_BYTES, size % ROW_BYTES
    convert(spool_blocks(spool, rows), path)  # overwrites a conversion the kill cut short
    os.remove(spool)
    note = f"{spool.name} -> {path.name}: {rows} rows" + (
        f", a torn last row of {dropped} bytes dropped" if dropped else "")
    return Salvage(rows, dropped, note)
