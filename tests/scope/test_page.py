"""One page's document without a browser: what it streams equals the file's last rows,
each event is marked once, the whole-run view and back (hil.scope.page)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from numpy.testing import assert_array_equal

from hil.record.rows import COLUMNS
from tests.scope.test_source import _row_text

pytest.importorskip("bokeh", reason="needs the scope extra (pip install -e '.[scope]')")


def _append(path, ticks):
    with open(path, "a") as fh:
        fh.write("".join(_row_text(k) for k in ticks))


def _page(tmp_path, window_s=0.5):
    from bokeh.document import Document

    from hil.scope.page import Page
    from hil.scope.state import ScopeState

    (tmp_path / "signals.csv").write_text(",".join(COLUMNS) + "\n")
    state = ScopeState(tmp_path, window_s=window_s)
    return state, Page(Document(), state)


def test_streamed_rows_are_the_files_last_rows(tmp_path):
    from hil.scope.page import PLOTTED

    state, page = _page(tmp_path)
    path = tmp_path / "signals.csv"
    for part in range(7):
        _append(path, range(part * 130, (part + 1) * 130))
        state.poll()
        page.update()
    expected = np.loadtxt(path, delimiter=",", skiprows=1)[-500:]  # 0.5 s at 1 kHz
    data = page.source.data
    assert set(data) == set(PLOTTED)
    for name in PLOTTED:
        assert_array_equal(np.asarray(data[name]), expected[:, COLUMNS.index(name)])


def test_each_event_is_marked_once_and_others_are_not(tmp_path):
    state, page = _page(tmp_path)
    events = tmp_path / "events.jsonl"
    kinds = ["rejected", "safe_state", "rejected", "reenable", "not_a_mark"]
    for i, kind in enumerate(kinds):
        with open(events, "a") as fh:
            fh.write(json.dumps({"t_s": i * 0.1, "tick": i * 100, "kind": kind,
                                 "detail": f"#{i}"}) + "\n")
        state.poll()
        page.update()
        page.update()  # nothing new: nothing added
    assert list(page.events.data["kind"]) == kinds[:-1]
    assert list(page.events.data["detail"]) == ["#0", "#1", "#2", "#3"]


def test_whole_run_view_and_back(tmp_path):
    from hil.scope.state import MAX_BUCKETS

    state, page = _page(tmp_path)
    path = tmp_path / "signals.csv"
    n = 3 * MAX_BUCKETS + 17  # buckets merged at least once
    _append(path, range(n))
    state.poll()
    page.update()
    page.choice.active = 1  # what the browser's button sends
    assert page.mode == "whole"
    rows = np.loadtxt(path, delimiter=",", skiprows=1)
    data = page.source.data
    assert len(data["t_s"]) <= 2 * MAX_BUCKETS + 2 * state.envelope.bucket_rows
    for name in ("err_az_rad", "tau_applied_el_nm", "t_s"):
        col = rows[:, COLUMNS.index(name)]
        assert np.min(data[name]) == col.min() and np.max(data[name]) == col.max()
    page.choice.active = 0
    assert page.mode == "last"
    assert_array_equal(np.asarray(page.source.data["tick"]), rows[-500:, 1])


def _integrity_errors(doc) -> list[str]:
    from bokeh.core.validation import check_integrity

    issues = check_integrity([m for r in doc.roots for m in r.references()])
    return [f"{e.code} {e.name}: {e.extra}" for e in issues.error]


def test_a_page_opened_before_the_first_row_has_every_column(tmp_path):
    """hil loop --scope with a browser already open: the page exists before the run has
    written anything, and must validate then (Bokeh logged E-1001 BAD_COLUMN_NAME for
    each glyph on the run's console), and when the rows come."""
    from bokeh.document import Document

    from hil.scope.page import PLOTTED, Page
    from hil.scope.state import ScopeState

    state = ScopeState(tmp_path, window_s=0.5)  # nothing written yet: not even a header
    page = Page(Document(), state)
    assert _integrity_errors(page.doc) == []
    assert set(page.source.data) == set(PLOTTED)
    (tmp_path / "signals.csv").write_text(",".join(COLUMNS) + "\n")
    _append(tmp_path / "signals.csv", range(40))
    state.poll()
    page.update()
    assert _integrity_errors(page.doc) == []
    assert_array_equal(np.asarray(page.source.data["tick"]), np.arange(40))
