"""Every row of the signals formats' suffix table (hil.record.formats.SIGNAL_FORMATS) keeps
the contract the rest of the code relies on: parametrised over the table itself, so a
format added to it is held to the same tests."""

from __future__ import annotations

import importlib.util
import math

import numpy as np
import pytest

from hil.record.formats import SIGNAL_FORMATS, ReadNotes
from hil.record.rows import COLUMNS
from hil.record.signals_file import (
    check_signals_name,
    count_rows,
    find_signals,
    iter_signals,
    read_signals,
    signal_writer,
)

FORMATS = [pytest.param(fmt, id=suffix, marks=pytest.mark.skipif(
    fmt.module is not None and importlib.util.find_spec(fmt.module) is None,
    reason=f"the {fmt.extra} extra is not installed")) for suffix, fmt in SIGNAL_FORMATS.items()]


def _rows(n: int) -> np.ndarray:
    rng = np.random.default_rng(7)
    data = rng.standard_normal((n, len(COLUMNS))) * 10.0 ** rng.integers(-12, 6, (n, len(COLUMNS)))
    data[:, 0] = np.arange(n) * 1e-3
    data[:, 1] = np.arange(n)
    data[::97, 21] = math.nan  # rtt_us: NaN where no command answered
    return data


@pytest.mark.parametrize("fmt", FORMATS)
def test_every_format_round_trips_every_double_in_chunks(tmp_path, fmt):
    path = tmp_path / f"signals{fmt.suffix}"
    assert check_signals_name(path.name) == path.name and fmt.suffix in SIGNAL_FORMATS
    data = _rows(2500)
    seen = []
    writer = signal_writer(path, observers=(seen.append,))
    for i, row in enumerate(data.tolist()):
        writer.append(row)
        if i % 300 == 0:
            writer.flush()
    writer.close()
    assert len(seen) == 2500 and writer.rows_written == 2500
    assert count_rows(path) == fmt.count_rows(path) == 2500
    assert fmt.columns(path) == list(COLUMNS)
    assert find_signals(tmp_path) == path
    assert not any(p.exists() for p in fmt.pending(path))  # nothing left beside the file
    back = read_signals(path)
    for i, name in enumerate(COLUMNS):
        np.testing.assert_array_equal(back[name], data[:, i], err_msg=name)  # bit for bit
    notes = ReadNotes()
    sizes = [len(c["tick"]) for c in iter_signals(path, chunk_rows=1000, columns=["tick"],
                                                  notes=notes)]
    assert sizes == [1000, 1000, 500] and notes.rows == 2500 and not notes.bad_lines


@pytest.mark.parametrize("fmt", FORMATS)
def test_recovering_a_complete_file_changes_nothing(tmp_path, fmt):
    path = tmp_path / f"signals{fmt.suffix}"
    writer = signal_writer(path)
    for row in _rows(400).tolist():
        writer.append(row)
    writer.close()
    before = read_signals(path)
    salvage = fmt.recover(path)
    assert salvage.rows == 400 and salvage.dropped_bytes == 0
    after = read_signals(path)
    for name in COLUMNS:
        np.testing.assert_array_equal(after[name], before[name])


@pytest.mark.parametrize("fmt", FORMATS)
def test_an_empty_run_is_a_file_with_the_columns_and_no_rows(tmp_path, fmt):
    path = tmp_path / f"signals{fmt.suffix}"
    signal_writer(path).close()
    assert count_rows(path) == 0
    assert list(read_signals(path)) == list(COLUMNS)
