"""Result rows on disk: a journal written chunk by chunk, then results.csv and .parquet.

A campaign directory holds:

- ``journal.csv``: every finished case, appended (and flushed to disk) as each chunk
  returns, in the order chunks finish. It is what ``--resume`` reads: a case whose key is
  in it is not run again. A line cut short by a crash is ignored.
- ``results.csv`` and ``results.parquet`` (pyarrow, the ``parquet`` extra): one row per case
  of the spec, sorted by case index, written when the campaign is complete. Both are a
  function of the rows alone, so an interrupted and resumed campaign writes the same files
  as an uninterrupted one. Without pyarrow the CSV is written and a note says why the
  Parquet file is missing.

Columns: ``index``, ``case`` (the key), every factor of :mod:`.cases`, every metric of
:mod:`.engine` (``az.mean_abs_error_rad`` is μθ of Eq. 17 for azimuth, ...). Floats are
written with ``repr`` (they read back bit for bit); an empty field is a None (a step that
never settled, a metric of a run that diverged).

Memory does not grow with the number of cases beyond one (index, offset) pair per row:
the sorted files are copied from the journal line by line.
"""

from __future__ import annotations

import csv
import io
import os
from collections.abc import Iterable, Iterator, Sequence
from pathlib import Path
from typing import Any, TextIO

from hil.engine.runner import METRICS
from hil.errors import ConfigError

from .cases import FACTORS, SCENARIO_FIELDS

__all__ = ["COLUMNS", "Journal", "KINDS", "finalize", "have_pyarrow", "iter_rows"]

JOURNAL = "journal.csv"
RESULTS_CSV = "results.csv"
RESULTS_PARQUET = "results.parquet"
COLUMNS: tuple[str, ...] = ("index", "case", *FACTORS, *METRICS)

# the text columns: "mismatch" is the factor's normalised text ("nominal", "inertia=1.3,...")
_STR = {"case", "controller", "preset", "scenario", "mismatch", "ended", "plant_fmu",
        "plant_map", *(f.factor for f in SCENARIO_FIELDS if f.kind == "str")}
_INT = {"index", "seed", "end_stop_hits", "controller_clipped_ticks", "wire_clipped_commands",
        "safe_state_entries"}
_BOOL = {"quantize_wire", "az.diverged", "el.diverged"}
#: column -> "str" | "int" | "bool" | "float" (floats and strings may be empty: None)
KINDS: dict[str, str] = {c: "str" if c in _STR else "int" if c in _INT else
                         "bool" if c in _BOOL else "float" for c in COLUMNS}


def _cell(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        return repr(v)
    return str(v)


def _parse(kind: str, s: str) -> Any:
    if s == "":
        return None
    if kind == "float":
        return float(s)
    if kind == "int":
        return int(s)
    if kind == "bool":
        if s not in ("True", "False"):
            raise ValueError(s)
        return s == "True"
    return s


def _line(row: dict[str, Any]) -> str:
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerow([_cell(row[c]) for c in COLUMNS])
    return buf.getvalue()


def _header() -> str:
    return ",".join(COLUMNS) + "\n"


class Journal:
    """``journal.csv`` of a campaign directory: append rows, know which cases are done."""

    def __init__(self, directory: Path) -> None:
        self.path = Path(directory) / JOURNAL
        self._file: TextIO | None = None

    def exists(self) -> bool:
        return self.path.is_file()

    def done(self) -> dict[str, int]:
        """Key -> index of every case in the journal (the complete lines)."""
        return {row["case"]: row["index"] for row, _, _ in _scan(self.path)}

    def append(self, rows: Iterable[dict[str, Any]]) -> None:
        """Write ``rows`` and flush them to disk (one chunk: one write)."""
        if self._file is None:
            new = not self.exists()
            if not new:
                _cut_partial_line(self.path)
            self._file = open(self.path, "a", encoding="utf-8", newline="")  # noqa: SIM115
            if new:
                self._file.write(_header())
        self._file.write("".join(_line(r) for r in rows))
        self._file.flush()
        os.fsync(self._file.fileno())

    def close(self) -> None:
        if self._file is not None:
            self._file.close()
            self._file = None


def _cut_partial_line(path: Path) -> None:
    """Drop a last line without its newline (a write cut short), so appends start clean."""
    with open(path, "rb+") as fh:
        fh.seek(0, os.SEEK_END)
        size = fh.tell()
        if size == 0:
            return
        fh.seek(max(0, size - 65536))
        tail = fh.read()
        if tail.endswith(b"\n"):
            return
        cut = tail.rfind(b"\n")
        fh.truncate(size - len(tail) + cut + 1 if cut >= 0 else 0)


def _scan(path: Path) -> Iterator[tuple[dict[str, Any], int, int]]:
    """(row, byte offset, byte length) of every complete, well-formed journal line."""
    if not path.is_file():
        return
    kinds = [KINDS[c] for c in COLUMNS]
    with open(path, "rb") as fh:
        header = fh.readline()
        if header.decode("utf-8").rstrip("\n").split(",") != list(COLUMNS):
            raise ConfigError(f"{path}: written by another version of hil sweep (other "
                              "columns); start a new campaign directory")
        offset = len(header)
        for line_no, raw in enumerate(fh, start=2):
            length = len(raw)
            if raw.endswith(b"\n"):  # a line without its newline was cut short: ignored
                yield _parse_line(path, line_no, raw, kinds), offset, length
            offset += length


def _parse_line(path: Path, line_no: int, raw: bytes, kinds: list[str]) -> dict[str, Any]:
    """One complete journal line, typed. A complete line that does not parse is not a
    crash's cut (those have no newline): it is refused, naming the line and the column,
    instead of the case silently counting as not run."""
    column = None
    try:
        cells = next(csv.reader([raw.decode("utf-8")]))
        if len(cells) != len(COLUMNS):
            raise ValueError(f"{len(cells)} fields, {len(COLUMNS)} expected")
        row = {}
        for column, kind, cell in zip(COLUMNS, kinds, cells, strict=True):
            row[column] = _parse(kind, cell)
        return row
    except (ValueError, StopIteration, UnicodeDecodeError) as exc:
        where = f" column {column} ({KINDS[column]})" if column else ""
        raise ConfigError(f"{path}:{line_no}:{where} cannot be read: {exc}") from None


def iter_rows(path: Path) -> Iterator[dict[str, Any]]:
    """The rows of a results.csv (or journal.csv), typed."""
    for row, _, _ in _scan(Path(path)):
        yield row


def have_pyarrow() -> bool:
    try:
        import pyarrow  # noqa: F401
        import pyarrow.parquet  # noqa: F401
    except ImportError:
        return False
    return True


def _schema() -> Any:
    import pyarrow as pa

    types = {"str": pa.string(), "int": pa.int64(), "bool": pa.bool_(), "float": pa.float64()}
    return pa.schema([(c, types[KINDS[c]]) for c in COLUMNS])


def finalize(directory: Path, keys: Sequence[str], batch_rows: int = 5000) -> dict[str, Any]:
    """Write results.csv (and results.parquet) from the journal: the cases ``keys`` (the
    spec's, in case order) that are done, one row each, sorted by index.

    Returns what was written: rows, missing cases, the files, a note without pyarrow.
    """
    directory = Path(directory)
    journal = directory / JOURNAL
    wanted = set(keys)
    where: dict[str, tuple[int, int, int]] = {}
    for row, off, length in _scan(journal):
        k = row["case"]
        if k in wanted and k not in where:
            where[k] = (row["index"], off, length)
    order = sorted(where.values())
    csv_path = directory / RESULTS_CSV
    tmp = csv_path.with_suffix(".csv.tmp")
    with open(journal, "rb") as src, open(tmp, "wb") as dst:
        dst.write(_header().encode())
        for _, off, length in order:
            src.seek(off)
            dst.write(src.read(length))
    tmp.replace(csv_path)
    out: dict[str, Any] = {"rows": len(order), "missing": len(wanted) - len(where),
                           "files": [str(csv_path)], "note": None}
    if not have_pyarrow():
        out["note"] = ("results.parquet not written: pyarrow is not installed "
                       "(pip install -e '.[parquet]'); results.csv has the same rows")
        return out
    import pyarrow as pa
    import pyarrow.parquet as pq

    schema = _schema()
    pq_path = directory / RESULTS_PARQUET
    tmp = pq_path.with_suffix(".parquet.tmp")
    with pq.ParquetWriter(tmp, schema) as writer:
        batch: list[dict[str, Any]] = []
        for row in iter_rows(csv_path):
            batch.append(row)
            if len(batch) >= batch_rows:
                writer.write_table(pa.Table.from_pylist(batch, schema=schema))
                batch = []
        if batch or not order:
            writer.write_table(pa.Table.from_pylist(batch, schema=schema))
    tmp.replace(pq_path)
    out["files"].append(str(pq_path))
    return out
