"""signals.parquet (the ``parquet`` extra, pyarrow): one float64 column per signal, zstd, a
row group per :data:`hil.record.formats.spool.CHUNK_ROWS` rows; each column's unit (from
its name) in the field's metadata. Written through the spool (hil.record.formats.spool)."""

from __future__ import annotations

import functools
from collections.abc import Iterable, Sequence
from pathlib import Path

import numpy as np

from hil.record.formats import spool
from hil.record.formats.base import Chunks, ReadNotes, Salvage, SignalFormat
from hil.record.rows import COLUMNS


def convert(blocks: Iterable[np.ndarray], path: Path) -> None:
    """Spool blocks (rows, columns) into ``path``."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    schema = pa.schema([pa.field(n, pa.float64(), metadata={"unit": spool.unit_of(n)})
                        for n in COLUMNS])
    with pq.ParquetWriter(path, schema, compression="zstd") as out:
        wrote = False
        for block in blocks:
            out.write_table(pa.Table.from_arrays(
                [pa.array(np.ascontiguousarray(block[:, i])) for i in range(len(COLUMNS))],
                schema=schema))
            wrote = True
        if not wrote:
            out.write_table(schema.empty_table())


def iter_chunks(path: Path, chunk_rows: int, names: Sequence[str] | None,
                notes: ReadNotes | None) -> Chunks:
    import pyarrow.parquet as pq

    pf = pq.ParquetFile(path)
    want = list(names) if names is not None else pf.schema_arrow.names
    for batch in pf.iter_batches(batch_size=chunk_rows, columns=want):
        chunk = {n: batch.column(n).to_numpy(zero_copy_only=False).astype(float) for n in want}
        if notes is not None:
            notes.rows += batch.num_rows
        yield chunk


def count_rows(path: Path) -> int:
    import pyarrow.parquet as pq

    return int(pq.ParquetFile(path).metadata.num_rows)


def columns(path: Path) -> list[str]:
    import pyarrow.parquet as pq

    return list(pq.ParquetFile(path).schema_arrow.names)


def recover(path: Path) -> Salvage:
    return spool.recover(path, convert, count_rows)


FORMAT = SignalFormat(
    suffix=".parquet", module="pyarrow", extra="parquet",
    writer=functools.partial(spool.SpoolWriter, convert=convert), chunks=iter_chunks,
    count_rows=count_rows, columns=columns, recover=recover,
    pending=lambda path: [spool.spool_path(path)],
)
