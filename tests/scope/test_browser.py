"""The scope in a real browser (headless Chromium over the DevTools protocol) against a
`hil loop` run while it runs, after it was SIGINTed, and after it finished: the page draws
(a screenshot is not blank), updates (two screenshots seconds apart differ), and what it
holds equals the signals file (the /data endpoint and the browser's own ColumnDataSource,
both compared with the file's rows of the same ticks). Waits are generous; nothing is
timed. ``HIL_SCOPE_SCREENSHOT=PATH`` keeps the live screenshot (docs/scope.png is one)."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
import urllib.request
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from numpy.testing import assert_array_equal

from hil.record.rows import COLUMNS
from tests.scope.browser import Browser, chromium_path, pixels

pytest.importorskip("bokeh", reason="needs the scope extra (pip install -e '.[scope]')")
pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(chromium_path() is None,
                       reason="needs Debian's chromium (apt-get install chromium)"),
]

PAGE_HAS = ("t_s", "tick", "ref_az_rad", "theta_el_rad", "err_az_rad", "err_el_rad",
            "tau_cmd_az_nm", "tau_applied_el_nm", "hull_pitch_rad", "tick_late_us")
WAIT_S = 240.0  # generous: the machine is shared; no speed is asserted
LIVE_S = 600  # the live run's length: SIGINTed long before


def _loop(out: Path, duration_s: float, *extra: str) -> subprocess.Popen[bytes]:
    return subprocess.Popen([sys.executable, "-m", "hil", "loop", "--duration-s",
                             str(duration_s), "--out", str(out), *extra],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)


def _file_rows(path: Path) -> np.ndarray:
    """The complete rows of the signals file now (independently of hil.scope's reader)."""
    data = path.read_bytes()
    lines = data[: data.rfind(b"\n") + 1].decode().splitlines()
    if not lines:  # not even the header flushed yet
        return np.zeros((0, len(COLUMNS)))
    assert lines[0].split(",") == list(COLUMNS)
    if len(lines) == 1:
        return np.zeros((0, len(COLUMNS)))
    return np.loadtxt(lines[1:], delimiter=",", ndmin=2)


def _wait(cond, what: str, timeout_s: float = WAIT_S) -> Any:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        value = cond()
        if value:
            return value
        time.sleep(0.5)
    raise AssertionError(f"not within {timeout_s:g} s: {what}")


def _endpoint(url: str, last: int) -> dict[str, Any]:
    with urllib.request.urlopen(f"{url}data?last={last}", timeout=60) as r:
        return json.load(r)


def _as_rows(body: dict[str, Any]) -> tuple[np.ndarray, list[int]]:
    """The endpoint's rows, and the file's column index of each of their columns."""
    names = body["columns"]
    assert set(PAGE_HAS) <= set(names)
    data = body["data"]
    rows = np.column_stack([np.array([np.nan if v is None else v for v in data[c]], float)
                            for c in names])
    return rows, [COLUMNS.index(c) for c in names]


def _same_as_file(body: dict[str, Any], file_rows: np.ndarray) -> None:
    """The page's rows are consecutive ticks and equal the file's rows of those ticks."""
    page_rows, cols = _as_rows(body)
    ticks = page_rows[:, cols.index(COLUMNS.index("tick"))].astype(int)
    assert len(ticks) and (np.diff(ticks) == 1).all()
    assert_array_equal(file_rows[:, COLUMNS.index("tick")], np.arange(len(file_rows)))
    assert ticks[-1] < len(file_rows)
    assert_array_equal(page_rows, file_rows[ticks[0]: ticks[-1] + 1, cols])


BROWSER_ROWS = """(() => {
  const d = Bokeh.documents[0]; if (!d) return null;
  const s = d.get_model_by_name('signals'); if (!s) return null;
  const g = (k) => { const x = s.data; const a = (x instanceof Map) ? x.get(k) : x[k];
                     return a ? Array.from(a) : null; };
  const t = g('tick'); if (!t || !t.length) return null;
  const n = Math.min(t.length, %d);
  return {rows: t.length, tick: t.slice(-n), err_az_rad: g('err_az_rad').slice(-n),
          tau_applied_el_nm: g('tau_applied_el_nm').slice(-n)};
})()"""

BROWSER_EVENT_KINDS = """(() => {
  const s = Bokeh.documents[0].get_model_by_name('events'); const x = s.data;
  return Array.from((x instanceof Map) ? x.get('kind') : x.kind); })()"""


def _browser_matches_file(browser: Browser, file_rows: np.ndarray, last: int = 400) -> dict:
    got = browser.wait_for(BROWSER_ROWS % last, WAIT_S)
    ticks = np.array(got["tick"], dtype=int)
    assert (np.diff(ticks) == 1).all() and ticks[-1] < len(file_rows)
    for name in ("err_az_rad", "tau_applied_el_nm"):
        assert_array_equal(np.array(got[name], float), file_rows[ticks, COLUMNS.index(name)])
    return got


def _not_blank(png: bytes) -> np.ndarray:
    px = pixels(png)
    assert px.std() > 10.0, "the screenshot is blank"
    # traces drawn: many pixels that are neither white nor grey (the lines' colours)
    coloured = (px.max(axis=2).astype(int) - px.min(axis=2)) > 60
    assert coloured.mean() > 0.002, "no coloured trace on the page"
    return px


@pytest.fixture
def cleanup():
    things: list[Any] = []
    yield things
    for thing in reversed(things):
        if isinstance(thing, subprocess.Popen):
            if thing.poll() is None:
                thing.kill()
            thing.wait()
        else:
            thing.stop() if hasattr(thing, "stop") else thing.close()


def test_scope_follows_a_live_run_and_its_sigint(tmp_path, cleanup):
    from hil.scope.launch import start_scope

    out = tmp_path / "live"
    # a road (the hull moves) with corrupted frames (rejected: marks on the time axis)
    loop = _loop(out, LIVE_S, "--scenario", "road", "--faults", "corrupt=0.002")
    cleanup.append(loop)
    signals = out / "signals.csv"
    _wait(lambda: signals.is_file() and len(_file_rows(signals)) > 500, "the run writes rows")
    scope = start_scope(out, port=0, window_s=5.0)
    cleanup.append(scope)
    browser = Browser()
    cleanup.append(browser)
    browser.open(scope.url)
    browser.wait_for(BROWSER_ROWS % 1, WAIT_S)
    time.sleep(2.0)  # let a few updates arrive and draw
    first = _not_blank(browser.screenshot_png())
    time.sleep(4.0)
    second_png = browser.screenshot_png()
    second = _not_blank(second_png)
    assert first.shape == second.shape
    assert (first != second).any(axis=2).mean() > 0.001, "the page did not update"
    if os.environ.get("HIL_SCOPE_SCREENSHOT"):
        Path(os.environ["HIL_SCOPE_SCREENSHOT"]).write_bytes(second_png)

    # what it holds is the file: the endpoint (the server's copy of the page) and the
    # browser's own data, against the file's rows of the same ticks
    body = _endpoint(scope.url, 3000)
    assert body["mode"] == "last" and body["rows"] > 0
    rows_now = _file_rows(signals)
    _same_as_file(body, rows_now)
    _browser_matches_file(browser, rows_now)
    if '"rejected"' in (out / "events.jsonl").read_text():
        assert "rejected" in browser.wait_for(BROWSER_EVENT_KINDS, WAIT_S)
    assert loop.poll() is None, "the run ended before the live checks: not a live test"

    # SIGINT: the run closes its recording; the page ends on the file's last rows
    loop.send_signal(signal.SIGINT)
    assert loop.wait(WAIT_S) == 130, loop.stderr.read().decode() if loop.stderr else ""
    final = _file_rows(signals)
    n = len(final)

    def caught_up() -> dict[str, Any] | None:
        b = _endpoint(scope.url, 5000)
        last_tick = b["data"].get("tick", [None])[-1] if b["rows"] else None
        return b if b["ended"] == "interrupted" and last_tick == n - 1 else None

    body = _wait(caught_up, "the page shows the interrupted run's last row")
    assert body["page_rows"] == min(n, 5000)  # the window: 5 s at 1 kHz
    page_rows, cols = _as_rows(body)
    assert_array_equal(page_rows, final[-body["rows"]:, cols])
    # the browser too (it may trail the server's copy by a few updates: waited for)
    browser.wait_for((BROWSER_ROWS % 1) + f".tick[0] === {n - 1}", WAIT_S)
    _browser_matches_file(browser, final)
    _not_blank(browser.screenshot_png())
    events = [json.loads(ln) for ln in (out / "events.jsonl").read_text().splitlines()]
    kinds = {e["kind"] for e in events}
    if "safe_state" in kinds:  # the SIGINT's trip to zero torque, marked on the time axis
        assert "safe_state" in browser.wait_for(BROWSER_EVENT_KINDS, WAIT_S)


def test_scope_of_a_finished_run_and_its_whole_run_view(tmp_path, cleanup):
    from hil.scope.launch import start_scope

    out = tmp_path / "done"
    loop = _loop(out, 3.0)
    cleanup.append(loop)
    assert loop.wait(WAIT_S) in (0, 1), loop.stderr.read().decode() if loop.stderr else ""
    rows = _file_rows(out / "signals.csv")
    assert len(rows) == 3000
    # served to other machines: --host 0.0.0.0, the page opened through another address
    # than the one the server printed (127.0.0.2, loopback too: no traffic leaves)
    scope = start_scope(out, port=0, host="0.0.0.0", window_s=10.0)
    cleanup.append(scope)
    browser = Browser()
    cleanup.append(browser)
    assert scope.url.startswith("http://127.0.0.1:")
    browser.open(scope.url.replace("127.0.0.1", "127.0.0.2"))
    got = browser.wait_for(BROWSER_ROWS % 5000, WAIT_S)
    assert got["rows"] == 3000  # all of a run shorter than the window
    _browser_matches_file(browser, rows, last=5000)
    body = _endpoint(scope.url, 100_000)
    assert body["ended"] == "completed" and body["rows"] == 3000
    page_rows, cols = _as_rows(body)
    assert_array_equal(page_rows, rows[:, cols])
    time.sleep(1.0)
    _not_blank(browser.screenshot_png())

    # the whole run on demand: the button, clicked in the page, reaches the server
    browser.evaluate("Bokeh.documents[0].get_model_by_name('mode').active = 1")
    body = _wait(lambda: (b := _endpoint(scope.url, 100_000))["mode"] == "whole" and b,
                 "the page switches to the whole run")
    whole, cols = _as_rows(body)
    for name in ("err_az_rad", "tau_cmd_el_nm", "t_s"):
        i = COLUMNS.index(name)
        assert np.nanmin(whole[:, cols.index(i)]) == np.nanmin(rows[:, i])
        assert np.nanmax(whole[:, cols.index(i)]) == np.nanmax(rows[:, i])
    _not_blank(browser.screenshot_png())


def test_chromium_is_what_ci_installs():
    """.ci/run installs the browser these tests need (they would skip without it)."""
    ci = (Path(__file__).resolve().parents[2] / ".ci" / "run").read_text()
    assert "chromium" in ci and "scope" in ci
    assert shutil.which("chromium") or shutil.which("chromium-browser")
