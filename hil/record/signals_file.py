"""The signals file: one row per tick, streamed to disk, read back in chunks.

The same columns come out of the offline simulator and of the bridge, so a run over the
bus and an offline run compare column by column. Row k is the plant at t = k*dt_s (before
it is stepped with the command of that tick).

Formats, chosen by the file name's suffix (``--signals NAME``, like ``--traffic``), one
module each under hil.record.formats and one row each of its suffix table
(:data:`SIGNAL_FORMATS`):

- ``.csv`` (default, ``signals.csv``): text, ``%.17g`` (every double round-trips),
  ~0.4 MB/s at 1 kHz;
- ``.parquet`` (the ``parquet`` extra, pyarrow) and ``.mf4`` (the ``mdf`` extra, asammdf:
  ASAM MDF 4, what CANape, CANoe and the asammdf GUI open; channel units from the column
  names): compressed float64 columns, through a raw spool during the run.

Writers take rows cheaply (:meth:`SignalWriter.append`), write them when told
(:meth:`SignalWriter.flush`, in the loop's slack) and hand every row written to their
``observers`` (the streaming metrics, hil.record.metrics) at that moment, so nothing is read
back at the end of a run. Readers give the file in chunks (:func:`iter_signals`); memory
stays flat whatever the run's length. This module dispatches on the table; nothing here
knows a format's layout.
"""

from __future__ import annotations

import importlib
from collections.abc import Iterator, Sequence
from pathlib import Path

import numpy as np

from hil.errors import ConfigError
from hil.record.formats import SIGNAL_FORMATS, ReadNotes, SignalFormat
from hil.record.formats.csv import CsvSignalWriter
from hil.record.rows import COLUMNS, INDEX, Observer, SignalWriter, signal_row

__all__ = ["COLUMNS", "INDEX", "SIGNAL_FORMATS", "CsvSignalWriter", "MissingExtraError",
           "Observer", "ReadNotes", "SignalWriter", "check_signals_name", "count_rows",
           "find_signals", "iter_signals", "read_signals", "require_module", "signal_format",
           "signal_row", "signal_writer"]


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


def signal_format(path: Path | str, what: str | None = None) -> SignalFormat:
    """The format of ``path`` (by suffix), its extra checked; one-line errors otherwise."""
    suffix = Path(path).suffix.lower()
    fmt = SIGNAL_FORMATS.get(suffix)
    if fmt is None:
        where = f"{what}: unknown format" if what else f"{path}: unknown signals format"
        raise ConfigError(f"{where} {suffix or '(no suffix)'!r} "
                          f"(known: {', '.join(SIGNAL_FORMATS)})")
    if fmt.module is not None and fmt.extra is not None:
        require_module(fmt.module, fmt.extra, what or f"{path}:")
    return fmt


def check_signals_name(name: str) -> str:
    """``name`` if it is a plain file name of a known format whose extra is installed."""
    if not name or Path(name).name != name:
        raise ConfigError(f"--signals must be a file name in the run directory (like "
                          f"signals.parquet), got {name!r}")
    signal_format(name, f"--signals {name}")
    return name


def signal_writer(path: Path, observers: Sequence[Observer] = ()) -> SignalWriter:
    """The writer for ``path``'s format (by suffix)."""
    path = Path(path)
    check_signals_name(path.name)
    return signal_format(path).writer(path, observers)


def find_signals(run_dir: Path, name: str | None = None) -> Path | None:
    """The signals file of a run directory: ``name`` (summary.json's ``signals_file``) if
    it is there, else the first signals*.csv, .parquet or .mf4; None if there is none."""
    if name and (Path(run_dir) / name).is_file():
        return Path(run_dir) / name
    for suffix in SIGNAL_FORMATS:
        for p in sorted(Path(run_dir).glob(f"*{suffix}")):
            if p.stem.startswith("signals"):
                return p
    return None


# ------------------------------------------------------------------------------ reading
def iter_signals(path: Path, chunk_rows: int = 65536, columns: Sequence[str] | None = None,
                 notes: ReadNotes | None = None) -> Iterator[dict[str, np.ndarray]]:
    """The file's columns (or ``columns``) in chunks of at most ``chunk_rows`` rows.

    A damaged file raises :class:`ConfigError` (one line: where and why); with ``notes``
    (a :class:`ReadNotes`), what can be read is, and the notes say what could not.
    """
    path = Path(path)
    fmt = signal_format(path)
    try:
        yield from fmt.chunks(path, chunk_rows, columns, notes)
    except (ConfigError, OSError):
        raise
    except Exception as exc:  # noqa: BLE001 - a reader's own error on a damaged file
        # (pyarrow's ArrowInvalid, asammdf's MdfException, numpy's ValueError...): one line
        raise ConfigError(f"{path}: cannot read: {type(exc).__name__}: "
                          f"{str(exc).splitlines()[0] if str(exc) else ''}") from None


def read_signals(path: Path, columns: Sequence[str] | None = None) -> dict[str, np.ndarray]:
    """The whole file as float arrays (empty arrays for a header-only file): for tests and
    short runs; anything that must work for a run of any length uses :func:`iter_signals`."""
    chunks = list(iter_signals(path, columns=columns))
    if not chunks:
        names = list(columns) if columns is not None else signal_format(path).columns(path)
        return {n: np.zeros(0) for n in names}
    return {n: np.concatenate([c[n] for c in chunks]) for n in chunks[0]}


def count_rows(path: Path) -> int:
    """Rows in a signals file (file metadata for the binary formats, a line count for CSV)."""
    path = Path(path)
    return signal_format(path).count_rows(path)
