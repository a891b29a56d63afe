"""signals.mf4 (the ``mdf`` extra, asammdf): ASAM MDF 4, what CANape, CANoe and the asammdf
GUI open: one channel group with ``t_s`` as master and every column a channel whose unit
comes from its name (``_rad`` -> rad, ``_nm`` -> N*m, ...). Written through the spool
(hil.record.formats.spool)."""

from __future__ import annotations

import functools
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from hil.record.formats import spool
from hil.record.formats.base import Chunks, ReadNotes, Salvage, SignalFormat
from hil.record.rows import COLUMNS

MDF_FRAGMENT_BYTES = 1 << 20  # asammdf writes (and compresses) its data blocks this big:
# its default (4 MiB per fragment, whole groups at save) made save's memory grow with the run
COMMENT = "stabilizer-hil signals"


def convert(blocks: Iterable[np.ndarray], path: Path) -> None:
    """Spool blocks (rows, columns) into ``path``."""
    from asammdf import MDF, Signal

    mdf = MDF(version="4.10")
    mdf.configure(write_fragment_size=MDF_FRAGMENT_BYTES)
    try:
        first = True
        for block in blocks:
            t = np.ascontiguousarray(block[:, 0])
            cols = [np.ascontiguousarray(block[:, i]) for i in range(len(COLUMNS))]
            if first:
                mdf.append([Signal(c, t, name=n, unit=spool.unit_of(n))
                            for n, c in zip(COLUMNS, cols, strict=True)],
                           comment=COMMENT, common_timebase=True)
                first = False
            else:
                mdf.extend(0, [(t, None)] + [(c, None) for c in cols])
        if first:  # no rows: the channels, empty
            z = np.zeros(0)
            mdf.append([Signal(z, z, name=n, unit=spool.unit_of(n)) for n in COLUMNS],
                       comment=COMMENT, common_timebase=True)
        mdf.save(path, overwrite=True, compression=2)
    finally:
        mdf.close()


def _open(path: Path, names: Sequence[str] | None) -> tuple[Any, list[str], int]:
    from asammdf import MDF

    mdf = MDF(path)
    group = mdf.groups[0]
    have = [c.name for c in group.channels]
    want = list(names) if names is not None else [n for n in COLUMNS if n in have]
    return mdf, want, int(group.channel_group.cycles_nr)


def iter_chunks(path: Path, chunk_rows: int, names: Sequence[str] | None,
                notes: ReadNotes | None) -> Chunks:
    mdf, want, total = _open(path, names)
    try:
        for start in range(0, total, chunk_rows):
            sigs = mdf.select(want, record_offset=start, record_count=chunk_rows)
            chunk = {n: np.asarray(s.samples, dtype=float)
                     for n, s in zip(want, sigs, strict=True)}
            if notes is not None and chunk:
                notes.rows += len(next(iter(chunk.values())))
            yield chunk
    finally:
        mdf.close()


def count_rows(path: Path) -> int:
    mdf, _, total = _open(path, [])
    mdf.close()
    return total


def columns(path: Path) -> list[str]:
    mdf, want, _ = _open(path, None)
    mdf.close()
    return want


def recover(path: Path) -> Salvage:
    return spool.recover(path, convert, count_rows)


FORMAT = SignalFormat(
    suffix=".mf4", module="asammdf", extra="mdf",
    writer=functools.partial(spool.SpoolWriter, convert=convert), chunks=iter_chunks,
    count_rows=count_rows, columns=columns, recover=recover,
    pending=lambda path: [spool.spool_path(path)],
)
