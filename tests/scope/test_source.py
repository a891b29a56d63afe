"""The scope's reading of a run directory while it is written (hil.scope.source, .state):
whole lines only, nothing lost or doubled, bad lines counted, memory bounded."""

from __future__ import annotations

import json

import numpy as np
from numpy.testing import assert_array_equal

from hil.record.rows import COLUMNS
from hil.scope.source import RunSource, Tail
from hil.scope.state import MAX_BUCKETS, Envelope, ScopeState


def _row_text(k: int) -> str:
    vals = [k * 1e-3, k] + [np.sin(k * (i + 1) * 1e-2) for i in range(len(COLUMNS) - 2)]
    return ",".join(f"{v:.17g}" for v in vals) + "\n"


def test_tail_returns_whole_lines_only_and_the_rest_later(tmp_path):
    p = tmp_path / "f.txt"
    p.write_bytes(b"a,1\nb,2\nc,")
    tail = Tail(p)
    assert tail.read() == [b"a,1", b"b,2"]
    assert tail.read() == []  # "c," is half-written: it waits
    with open(p, "ab") as fh:
        fh.write(b"3\nd")
    assert tail.read() == [b"c,3"]


def test_csv_written_in_pieces_is_read_exactly_once_each_row(tmp_path):
    """Rows appended in odd byte-sized pieces (as a flush can cut a line) come out exactly as
    the whole file reads, none doubled or lost."""
    text = ",".join(COLUMNS) + "\n" + "".join(_row_text(k) for k in range(3000))
    path = tmp_path / "signals.csv"
    path.write_text("")
    src = RunSource(tmp_path)
    got = []
    pieces = np.random.default_rng(1).integers(1, 9000, size=200).cumsum()
    start = 0
    for end in [*pieces[pieces < len(text)], len(text)]:
        with open(path, "a") as fh:
            fh.write(text[start:end])
        start = end
        rows, _ = src.poll()
        if rows is not None:
            got.append(rows.data)
    data = np.concatenate(got)
    expected = np.loadtxt(path, delimiter=",", skiprows=1)
    assert src.columns == COLUMNS
    assert_array_equal(data, expected)


def test_bad_lines_are_counted_not_fatal(tmp_path):
    (tmp_path / "signals.csv").write_text(",".join(COLUMNS) + "\n" + _row_text(0)
                                          + "garbage,line\n" + _row_text(1))
    (tmp_path / "events.jsonl").write_text(
        json.dumps({"t_s": 0.5, "tick": 500, "kind": "safe_state", "detail": "watchdog"})
        + "\nnot json\n" + json.dumps([1, 2]) + "\n")
    src = RunSource(tmp_path)
    rows, events = src.poll()
    assert rows is not None and list(rows.data[:, 1]) == [0.0, 1.0]
    assert [e["kind"] for e in events] == ["safe_state"]
    assert src.bad_lines == 3


def test_summary_caught_half_written_keeps_the_last_good_one(tmp_path):
    p = tmp_path / "summary.json"
    p.write_text(json.dumps({"ended": "running"}))
    src = RunSource(tmp_path)
    src.poll()
    assert src.ended == "running" and not src.finished
    p.write_text('{"ended": "compl')
    src.poll()
    assert src.ended == "running"
    p.write_text(json.dumps({"ended": "completed"}))
    src.poll()
    assert src.finished


def test_columnar_run_is_shown_once_it_has_ended(tmp_path):
    (tmp_path / "signals.parquet").write_bytes(b"")
    src = RunSource(tmp_path)
    rows, _ = src.poll()
    assert rows is None and "spool reader" in src.note


def test_envelope_holds_min_and_max_of_every_bucket_through_halvings():
    """Fed in uneven chunks past MAX_BUCKETS (so buckets are merged), the envelope equals
    min/max computed directly over buckets of its final size."""
    rng = np.random.default_rng(7)
    n = 37_123
    data = np.column_stack([np.arange(n) * 1e-3, rng.normal(size=n), rng.normal(size=n)])
    data[1234, 1] = 50.0  # a one-tick spike must survive
    data[999, 2] = np.nan
    env = Envelope(3)
    for chunk in np.array_split(data, 71):
        env.add(chunk, 0)
    b = env.bucket_rows
    assert len(env.t_s) <= MAX_BUCKETS and b > 1
    full = len(env.t_s) * b
    assert n - full < 2 * b  # only the open bucket is not in t_s/lo/hi
    blocks = data[:full].reshape(-1, b, 3)
    assert_array_equal(env.t_s, blocks[:, 0, 0])
    assert_array_equal(env.hi, np.nanmax(blocks, axis=1))
    assert_array_equal(env.lo, np.nanmin(blocks, axis=1))
    t, vals = env.trace()
    assert len(t) == len(vals)
    assert np.nanmax(vals[:, 1]) == 50.0
    assert_array_equal(np.fmin.reduce(vals), np.nanmin(data, axis=0))
    assert_array_equal(np.fmax.reduce(vals), np.nanmax(data, axis=0))


def test_state_window_is_the_last_rows_and_cursors_see_each_row_once(tmp_path):
    path = tmp_path / "signals.csv"
    path.write_text(",".join(COLUMNS) + "\n")
    state = ScopeState(tmp_path, window_s=0.5)  # 500 rows at 1 kHz
    cursor, seen = 0, []
    for part in range(10):
        with open(path, "a") as fh:
            fh.write("".join(_row_text(k) for k in range(part * 120, (part + 1) * 120)))
        state.poll()
        rows, contiguous = state.rows_since(cursor)
        assert contiguous
        seen.extend(rows[:, 1])
        cursor = state.rows_total
    assert seen == list(range(1200))
    assert state.window_rows == 500
    assert_array_equal(state.window[:, 1], np.arange(700, 1200))
    rows, contiguous = state.rows_since(0)  # a page 1200 rows behind: the window anew
    assert not contiguous and len(rows) == 500


def test_a_finished_parquet_run_is_read_through_the_public_readers(tmp_path):
    """.parquet / .mf4: nothing while running, then every row once the run has ended."""
    import pytest

    pytest.importorskip("pyarrow", reason="needs the parquet extra")
    from hil.record.signals_file import read_signals, signal_writer

    writer = signal_writer(tmp_path / "signals.parquet")
    rows = [[float(x) for x in _row_text(k).split(",")] for k in range(1000)]
    for row in rows:
        writer.append(row)
    writer.flush()
    writer.close()
    (tmp_path / "summary.json").write_text(json.dumps({"ended": "running"}))
    state = ScopeState(tmp_path, window_s=100.0)
    assert state.poll() == 0 and "spool reader" in state.source.note
    (tmp_path / "summary.json").write_text(json.dumps({"ended": "completed",
                                                       "signals_file": "signals.parquet"}))
    while state.poll():
        pass
    expected = read_signals(tmp_path / "signals.parquet")
    assert state.rows_total == 1000
    assert_array_equal(state.window, np.column_stack([expected[c] for c in COLUMNS]))
