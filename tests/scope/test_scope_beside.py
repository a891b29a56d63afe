"""``hil loop --scope`` / ``hil run --scope``: the scope started beside the run, its address
printed before tick 0, following the run, serving the finished (or SIGINTed) run on a
terminal until Ctrl-C, ended with the run otherwise, and never outliving the run's process
(even a SIGKILLed one). Timing is not asserted: waits are generous, the machine is shared."""

from __future__ import annotations

import json
import os
import pty
import re
import select
import signal
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.request
from pathlib import Path
from typing import Any

import pytest

from tests.scope.test_cli_scope import _one_line_error

WAIT_S = 240.0
URL = re.compile(rb"scope: (http://127\.0\.0\.1:\d+/) \(hil scope ")
# 100 Hz leaves a wide slack on a loaded machine; the watchdog must cover 2 ticks
LOOP = ["loop", "--rate-hz", "100", "--watchdog-ms", "50", "--scope", "--scope-port", "0"]


def test_a_bad_scope_port_is_refused_before_the_run(capsys, tmp_path):
    pytest.importorskip("bokeh")
    line = _one_line_error(capsys, ["loop", "--scope", "--scope-port", "70000",
                                    "--out", str(tmp_path / "run")])
    assert "--scope-port" in line
    assert not (tmp_path / "run").exists()  # nothing made for a run that never started


def test_a_taken_scope_port_is_refused_before_the_run(capsys, tmp_path):
    pytest.importorskip("bokeh")
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        line = _one_line_error(capsys, ["run", "--bus", "virtual", "--scope", "--scope-port",
                                        str(port), "--out", str(tmp_path / "run")])
    assert f"127.0.0.1:{port}" in line and "--scope" in line
    assert not (tmp_path / "run").exists()


def test_without_bokeh_scope_names_the_extra(capsys, tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "bokeh", None)  # import bokeh -> ImportError
    line = _one_line_error(capsys, ["loop", "--scope", "--out", str(tmp_path / "run")])
    assert "scope extra" in line and "stabilizer-hil[scope]" in line


class _Hil:
    """``python -m hil ARGS`` with stdout (and stderr) on a pty (a terminal) or a pipe,
    its output read as it comes."""

    def __init__(self, args: list[str], tty: bool) -> None:
        env = {k: v for k, v in os.environ.items() if k != "HIL_STATUS"}
        argv = [sys.executable, "-m", "hil", *args]
        self.buf = b""
        if tty:
            self.fd, slave = pty.openpty()
            self.proc = subprocess.Popen(argv, stdout=slave, stderr=slave,
                                         stdin=subprocess.DEVNULL, env=env)
            os.close(slave)
        else:
            self.proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                         stdin=subprocess.DEVNULL, env=env)
            assert self.proc.stdout is not None
            self.fd = self.proc.stdout.fileno()

    def read_until(self, pattern: re.Pattern[bytes] | bytes, timeout_s: float = WAIT_S) -> Any:
        rx = pattern if isinstance(pattern, re.Pattern) else re.compile(re.escape(pattern))
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            m = rx.search(self.buf)
            if m:
                return m
            if not self._read(1.0) and self.proc.poll() is not None:
                break
        raise AssertionError(f"no {rx.pattern!r} in the output: {self.buf[-3000:]!r}")

    def _read(self, wait_s: float) -> bool:
        ready, _, _ = select.select([self.fd], [], [], wait_s)
        if not ready:
            return False
        try:
            data = os.read(self.fd, 65536)
        except OSError:  # EIO: the pty's other side is closed
            return False
        self.buf += data
        return bool(data)

    def finish(self, timeout_s: float = WAIT_S) -> int:
        deadline = time.monotonic() + timeout_s
        while self.proc.poll() is None and time.monotonic() < deadline:
            self._read(0.5)
        while self._read(0.2):
            pass
        return self.proc.wait(timeout=5)

    def kill(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait()
        if self.proc.stdout is None:
            os.close(self.fd)


@pytest.fixture
def hil_procs():
    procs: list[_Hil] = []
    yield procs
    for p in procs:
        p.kill()


def _data(url: str) -> dict[str, Any] | None:
    try:
        with urllib.request.urlopen(f"{url}data?last=1", timeout=30) as r:
            return json.load(r)
    except (urllib.error.URLError, ConnectionError, TimeoutError):
        return None


def _wait(cond, what: str) -> Any:
    deadline = time.monotonic() + WAIT_S
    while time.monotonic() < deadline:
        value = cond()
        if value:
            return value
        time.sleep(0.3)
    raise AssertionError(f"not within {WAIT_S:g} s: {what}")


def _file_rows(path: Path) -> int:
    return max(0, path.read_bytes().count(b"\n") - 1)  # complete rows below the header


def _serves(url: str) -> bool:
    return _data(url) is not None


@pytest.mark.slow
def test_on_a_terminal_the_scope_follows_the_run_then_serves_it_until_ctrl_c(tmp_path,
                                                                             hil_procs):
    pytest.importorskip("bokeh")
    out = tmp_path / "run"
    h = _Hil([*LOOP, "--duration-s", "4", "--out", str(out)], tty=True)
    hil_procs.append(h)
    url = h.read_until(URL).group(1).decode()
    # the address comes before the run: above the live status, not inside it
    assert b"plant" not in h.buf[: h.buf.index(b"scope: ")]
    live = _wait(lambda: (d := _data(url)) and d["ended"] == "running" and d["rows_read"] > 0
                 and d, "the scope reading the run while it runs")
    assert live["run_dir"] == str(out)
    h.read_until(b"still serving it at " + url.encode())
    # the scope re-reads the directory every few hundred ms: it catches up with the end
    body = _wait(lambda: (d := _data(url)) and d["ended"] == "completed" and d,
                 "the scope showing the completed run")
    assert body["rows_read"] == _file_rows(out / "signals.csv") == 400  # the whole run
    assert h.proc.poll() is None  # a terminal: it waits for Ctrl-C
    h.proc.send_signal(signal.SIGINT)
    assert h.finish() == 0, h.buf[-2000:]  # the run's exit code: it completed
    assert b"Traceback" not in h.buf
    assert not _serves(url)


@pytest.mark.slow
def test_a_sigint_run_is_served_after_it_and_the_exit_code_is_the_run_s(tmp_path, hil_procs):
    pytest.importorskip("bokeh")
    out = tmp_path / "run"
    h = _Hil([*LOOP, "--duration-s", "600", "--out", str(out)], tty=True)
    hil_procs.append(h)
    url = h.read_until(URL).group(1).decode()
    _wait(lambda: (d := _data(url)) and d["rows_read"] > 50, "rows in the scope")
    h.proc.send_signal(signal.SIGINT)  # the run's Ctrl-C: the scope's session is its own
    h.read_until(b"still serving it at ")
    body = _wait(lambda: (d := _data(url)) and d["ended"] == "interrupted" and d,
                 "the scope showing the interrupted run")
    assert body["rows_read"] == _file_rows(out / "signals.csv")
    h.proc.send_signal(signal.SIGINT)
    assert h.finish() == 130, h.buf[-2000:]
    assert b"Traceback" not in h.buf
    assert not _serves(url)


@pytest.mark.slow
def test_in_a_log_the_scope_ends_with_the_run(tmp_path, hil_procs):
    pytest.importorskip("bokeh")
    h = _Hil([*LOOP, "--duration-s", "2", "--out", str(tmp_path / "run")], tty=False)
    hil_procs.append(h)
    url = h.read_until(URL).group(1).decode()
    assert h.finish() == 0, h.buf[-2000:]
    assert b"still serving" not in h.buf and b"Traceback" not in h.buf
    assert h.buf.index(b"scope: ") < h.buf.index(b"plant ")  # before the first status line
    assert not _serves(url)


@pytest.mark.slow
def test_a_killed_run_takes_its_scope_with_it(tmp_path, hil_procs):
    pytest.importorskip("bokeh")
    h = _Hil([*LOOP, "--duration-s", "600", "--out", str(tmp_path / "run")], tty=False)
    hil_procs.append(h)
    url = h.read_until(URL).group(1).decode()
    _wait(lambda: (d := _data(url)) and d["rows_read"] > 0, "rows in the scope")
    h.proc.kill()  # SIGKILL: no clean-up runs in the run's process
    h.proc.wait()
    _wait(lambda: not _serves(url), "the scope ending when its run is gone")
