"""The signals file: one row per tick, streamed to disk, read back in chunks.

The same columns come out of the offline simulator and of the bridge, so a run over the
bus and an offline run compare column by column. Row k is the plant at t = k*dt_s (before
it is stepped with the command of that tick).

Formats, chosen by the file name's suffix (``--signals NAME``, like ``--traffic``):

- ``.csv`` (default, ``signals.csv``): text, ``%.17g`` (every double round-trips),
  ~0.4 MB/s at 1 kHz;
- ``.parquet`` (the ``parquet`` extra, pyarrow) and ``.mf4`` (the ``mdf`` extra, asammdf:
  ASAM MDF 4, what CANape, CANoe and the asammdf GUI open; channel units from the column
  names): compressed float64 columns (hil.record.columnar).

Writers take rows cheaply (:meth:`SignalWriter.append`), write them when told
(:meth:`SignalWriter.flush`, in the loop's slack) and hand every row written to their
``observers`` (the streaming metrics, hil.record.metrics) at that moment, so nothing is read
back at the end of a run. Readers give the file in chunks (:func:`iter_signals`); memory
stays flat whatever the run's length.
"""

from __future__ import annotations

import importlib
import itertools
from collections.abc import Iterator, Sequence
from pathlib import Path

import numpy as np

from hil.errors import ConfigError
from hil.record.rows import COLUMNS, INDEX, Observer, SignalWriter, signal_row

__all__ = ["COLUMNS", "FORMATS", "INDEX", "CsvSignalWriter", "MissingExtraError", "Observer",
           "SignalWriter", "check_signals_name", "count_rows", "find_signals", "iter_signals",
           "read_signals", "require_module", "signal_row", "signal_writer"]

class CsvSignalWriter(SignalWriter):
    """signals.csv: a header line, then ``%.17g`` (round-trips every double exactly)."""

    def __init__(self, path: Path, observers: Sequence[Observer] = ()) -> None:
        super().__init__(path, observers)
        self._file = open(self.path, "w", encoding="utf-8", newline="")  # noqa: SIM115
        self._file.write(",".join(COLUMNS) + "\n")
        self._fmt = ",".join(["%.17g"] * len(COLUMNS)) + "\n"

    def _write(self, rows: list[Sequence[float]]) -> None:
        fmt = self._fmt
        self._file.write("".join([fmt % tuple(row) for row in rows]))

    def _finish(self) -> None:
        self._file.flush()
        self._file.close()


# ------------------------------------------------------------------------------ formats
# suffix -> (python module it needs, or None; the extra of pyproject.toml that installs it)
FORMATS: dict[str, tuple[str | None, str | None]] = {
    ".csv": (None, None),
    ".parquet": ("pyarrow", "parquet"),
    ".mf4": ("asammdf", "mdf"),
}


class MissingExtraError(ConfigError):
    """A file format needs an optional dependency that is not installed (exit code 2)."""


def extra_hint(module: str, extra: str) -> str:
    return (f"needs {module}: install the {extra} extra "
            f"(pip install 'stabilizer-hil[{extra}]')")


def require_module(module: str, extra: str, what: str) -> None:
    """Raise :class:`MissingExtraError` (one line naming the extra) if ``module`` is absent."""
    try:
        importlib.import_module(module)
    except ImportError:
        raise MissingExtraError(f"{what} {extra_hint(module, extra)}") from None


def check_signals_name(name: str) -> str:
    """``name`` if it is a plain file name of a known format whose extra is installed."""
    if not name or Path(name).name != name:
        raise ConfigError(f"--signals must be a file name in the run directory (like "
                          f"signals.parquet), got {name!r}")
    suffix = Path(name).suffix.lower()
    if suffix not in FORMATS:
        raise ConfigError(f"--signals {name}: unknown format {suffix or '(no suffix)'!r} "
                          f"(known: {', '.join(FORMATS)})")
    module, extra = FORMATS[suffix]
    if module is not None and extra is not None:
        require_module(module, extra, f"--signals {name}")
    return name


def signal_writer(path: Path, observers: Sequence[Observer] = ()) -> SignalWriter:
    """The writer for ``path``'s format (by suffix)."""
    path = Path(path)
    suffix = path.suffix.lower()
    check_signals_name(path.name)
    if suffix == ".csv":
        return CsvSignalWriter(path, observers)
    from hil.record import columnar

    return columnar.writer(path, observers)


def find_signals(run_dir: Path, name: str | None = None) -> Path | None:
    """The signals file of a run directory: ``name`` (summary.json's ``signals_file``) if
    it is there, else the first signals*.csv, .parquet or .mf4; None if there is none."""
    if name and (Path(run_dir) / name).is_file():
        return Path(run_dir) / name
    for suffix in FORMATS:
        for p in sorted(Path(run_dir).glob(f"*{suffix}")):
            if p.stem.startswith("signals"):
                return p
    return None


# ------------------------------------------------------------------------------ reading
def iter_signals(path: Path, chunk_rows: int = 65536,
                 columns: Sequence[str] | None = None) -> Iterator[dict[str, np.ndarray]]:
    """The file's columns (or ``columns``) in chunks of at most ``chunk_rows`` rows."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix == ".csv":
        yield from _iter_csv(path, chunk_rows, columns)
        return
    if suffix not in FORMATS:
        raise ConfigError(f"{path}: unknown signals format {suffix!r} (known: "
                          f"{', '.join(FORMATS)})")
    module, extra = FORMATS[suffix]
    assert module is not None and extra is not None
    require_module(module, extra, f"{path}:")
    from hil.record import columnar

    yield from columnar.iter_chunks(path, chunk_rows, columns)


def _iter_csv(path: Path, chunk_rows: int,
              columns: Sequence[str] | None) -> Iterator[dict[str, np.ndarray]]:
    with open(path, encoding="utf-8", newline="") as fh:
        header = fh.readline().strip().split(",")
        names = list(columns) if columns is not None else header
        missing = [n for n in names if n not in header]
        if missing:
            raise ConfigError(f"{path}: no column {missing[0]!r}")
        use = [header.index(n) for n in names]
        while True:
            lines = [ln for ln in itertools.islice(fh, chunk_rows) if ln.strip()]
            if not lines:
                return
            data = np.loadtxt(lines, delimiter=",", usecols=use, ndmin=2, dtype=float)
            yield {n: data[:, i] for i, n in enumerate(names)}


def read_signals(path: Path, columns: Sequence[str] | None = None) -> dict[str, np.ndarray]:
    """The whole file as float arrays (empty arrays for a header-only file): for tests and
    short runs; anything that must work for a run of any length uses :func:`iter_signals`."""
    chunks = list(iter_signals(path, columns=columns))
    if not chunks:
        names = list(columns) if columns is not None else _header(Path(path))
        return {n: np.zeros(0) for n in names}
    return {n: np.concatenate([c[n] for c in chunks]) for n in chunks[0]}


def _header(path: Path) -> list[str]:
    if path.suffix.lower() == ".csv":
        with open(path, encoding="utf-8") as fh:
            return fh.readline().strip().split(",")
    return list(COLUMNS)


def count_rows(path: Path) -> int:
    """Rows in a signals file (file metadata for the binary formats, a line count for CSV)."""
    path = Path(path)
    if path.suffix.lower() == ".csv":
        with open(path, "rb") as fh:
            n = sum(chunk.count(b"\n") for chunk in iter(lambda: fh.read(1 << 20), b""))
        return max(0, n - 1)
    from hil.record import columnar

    return columnar.count_rows(path)
