"""Signals files in compressed float64 columns: Parquet (pyarrow) and MDF 4 (asammdf).

During the run the rows go to a raw spool beside the file (``.NAME.spool``: the float64
values of each row, appended in blocks of :data:`SPOOL_VALUES`): per row that is one
``array.extend``, no encoding, no compression, nothing that could take a tick's slack.
:meth:`ColumnarWriter.close` (on every way out of a run) converts the spool into the file
in chunks of :data:`CHUNK_ROWS` rows and removes it, so memory stays flat whatever the
length of the run; a spool left behind by a killed process is the complete recording in
raw form (``numpy.fromfile(spool).reshape(-1, len(COLUMNS))``).

Both formats keep every double exactly. MDF 4 is what CANape, CANoe and the asammdf GUI
open: one channel group with ``t_s`` as master and every column as a channel whose unit
comes from its name (``_rad`` -> rad, ``_nm`` -> N*m, ...). Parquet: one column per signal,
zstd, a row group per chunk.
"""

from __future__ import annotations

import array
import os
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from hil.record.rows import COLUMNS, Observer, SignalWriter

SPOOL_VALUES = 1 << 13  # float64 values buffered before each write to the spool (64 KiB)
CHUNK_ROWS = 1 << 16  # rows per Parquet row group / MDF extend when converting
MDF_FRAGMENT_BYTES = 1 << 20  # asammdf writes (and compresses) its data blocks this big:
# its default (4 MiB per fragment, whole groups at save) made save's memory grow with the run
UNITS = (("_rad_s", "rad/s"), ("_rad", "rad"), ("_nm", "N*m"), ("_us", "us"), ("_s", "s"),
         ("_ticks", "ticks"))


def unit_of(name: str) -> str:
    """The unit a column's name carries (``q_az_rad`` -> ``rad``), '' if none."""
    for suffix, unit in UNITS:
        if name.endswith(suffix):
            return unit
    return ""


class ColumnarWriter(SignalWriter):
    """Rows to a raw spool while the run lasts; converted to the format at :meth:`close`."""

    def __init__(self, path: Path, observers: Sequence[Observer] = ()) -> None:
        super().__init__(path, observers)
        self.spool_path = self.path.with_name(f".{self.path.name}.spool")
        self._spool = open(self.spool_path, "wb")  # noqa: SIM115
        self._buf = array.array("d")

    def _write(self, rows: list[Sequence[float]]) -> None:
        buf = self._buf
        for row in rows:
            buf.extend(row)
        if len(buf) >= SPOOL_VALUES:
            buf.tofile(self._spool)
            self._buf = array.array("d")

    def _finish(self) -> None:
        self._buf.tofile(self._spool)
        self._buf = array.array("d")
        self._spool.close()
        self._convert()
        os.remove(self.spool_path)

    def _chunks(self) -> Iterator[np.ndarray]:
        """The spool as (rows, columns) arrays of at most CHUNK_ROWS rows."""
        width = len(COLUMNS)
        with open(self.spool_path, "rb") as fh:
            while True:
                data = np.fromfile(fh, dtype=np.float64, count=CHUNK_ROWS * width)
                if data.size == 0:
                    return
                yield data.reshape(-1, width)

    def _convert(self) -> None:  # pragma: no cover - abstract
        raise NotImplementedError


class ParquetSignalWriter(ColumnarWriter):
    def _convert(self) -> None:
        import pyarrow as pa
        import pyarrow.parquet as pq

        schema = pa.schema([pa.field(n, pa.float64(), metadata={"unit": unit_of(n)})
                            for n in COLUMNS])
        with pq.ParquetWriter(self.path, schema, compression="zstd") as out:
            wrote = False
            for block in self._chunks():
                out.write_table(pa.Table.from_arrays(
                    [pa.array(np.ascontiguousarray(block[:, i])) for i in range(len(COLUMNS))],
                    schema=schema))
                wrote = True
            if not wrote:
                out.write_table(schema.empty_table())


class Mf4SignalWriter(ColumnarWriter):
    def _convert(self) -> None:
        from asammdf import MDF, Signal

        mdf = MDF(version="4.10")
        mdf.configure(write_fragment_size=MDF_FRAGMENT_BYTES)
        try:
            first = True
            for block in self._chunks():
                t = np.ascontiguousarray(block[:, 0])
                cols = [np.ascontiguousarray(block[:, i]) for i in range(len(COLUMNS))]
                if first:
                    mdf.append([Signal(c, t, name=n, unit=unit_of(n))
                                for n, c in zip(COLUMNS, cols, strict=True)],
                               comment="stabilizer-hil signals", common_timebase=True)
                    first = False
                else:
                    mdf.extend(0, [(t, None)] + [(c, None) for c in cols])
            if first:  # no rows: the channels, empty
                z = np.zeros(0)
                mdf.append([Signal(z, z, name=n, unit=unit_of(n)) for n in COLUMNS],
                           comment="stabilizer-hil signals", common_timebase=True)
            mdf.save(self.path, overwrite=True, compression=2)
        finally:
            mdf.close()


def writer(path: Path, observers: Sequence[Observer] = ()) -> SignalWriter:
    suffix = Path(path).suffix.lower()
    cls = {".parquet": ParquetSignalWriter, ".mf4": Mf4SignalWriter}[suffix]
    return cls(path, observers)


# ------------------------------------------------------------------------------ reading
def iter_chunks(path: Path, chunk_rows: int,
                columns: Sequence[str] | None) -> Iterator[dict[str, np.ndarray]]:
    if Path(path).suffix.lower() == ".parquet":
        import pyarrow.parquet as pq

        pf = pq.ParquetFile(path)
        names = list(columns) if columns is not None else pf.schema_arrow.names
        for batch in pf.iter_batches(batch_size=chunk_rows, columns=names):
            yield {n: batch.column(n).to_numpy(zero_copy_only=False).astype(float)
                   for n in names}
        return
    mdf, names, total = _open_mdf(path, columns)
    try:
        for start in range(0, total, chunk_rows):
            sigs = mdf.select(names, record_offset=start, record_count=chunk_rows)
            yield {n: np.asarray(s.samples, dtype=float) for n, s in zip(names, sigs,
                                                                          strict=True)}
    finally:
        mdf.close()


def _open_mdf(path: Path, columns: Sequence[str] | None) -> tuple[Any, list[str], int]:
    from asammdf import MDF

    mdf = MDF(path)
    group = mdf.groups[0]
    have = [c.name for c in group.channels]
    names = list(columns) if columns is not None else [n for n in COLUMNS if n in have]
    return mdf, names, int(group.channel_group.cycles_nr)


def count_rows(path: Path) -> int:
    if Path(path).suffix.lower() == ".parquet":
        import pyarrow.parquet as pq

        return int(pq.ParquetFile(path).metadata.num_rows)
    mdf, _, total = _open_mdf(path, [])
    mdf.close()
    return total
