"""`hil scope`'s refusals: one line, exit 2, never a traceback."""

from __future__ import annotations

import socket
import sys

import pytest

from hil.cli.main import main
from hil.scope.launch import ScopeStartError, start_scope


def _one_line_error(capsys, argv: list[str]) -> str:
    rc = main(argv)
    err = capsys.readouterr().err
    assert rc == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("hil: error: "), err
    return lines[0]


def test_missing_run_directory(capsys, tmp_path):
    line = _one_line_error(capsys, ["scope", str(tmp_path / "nope")])
    assert "no such run directory" in line


@pytest.mark.parametrize(("flag", "value"), [("--port", "70000"), ("--port", "-1"),
                                             ("--window-s", "0"), ("--window-s", "nan")])
def test_bad_numbers(capsys, tmp_path, flag, value):
    line = _one_line_error(capsys, ["scope", str(tmp_path), flag, value])
    assert flag in line


def test_without_bokeh_the_error_names_the_extra(capsys, tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "bokeh", None)  # import bokeh -> ImportError
    line = _one_line_error(capsys, ["scope", str(tmp_path)])
    assert "scope extra" in line and "stabilizer-hil[scope]" in line


def test_a_port_in_use_is_one_line(capsys, tmp_path):
    pytest.importorskip("bokeh", reason="needs the scope extra (bokeh)")
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        line = _one_line_error(capsys, ["scope", str(tmp_path), "--port", str(port)])
    assert f"127.0.0.1:{port}" in line


def test_start_scope_reports_what_the_scope_said(tmp_path):
    with pytest.raises(ScopeStartError, match="did not start"):
        start_scope(tmp_path / "nope", timeout_s=120)


def test_ctrl_c_stops_the_scope_without_a_traceback(tmp_path):
    import signal
    import subprocess

    pytest.importorskip("bokeh", reason="needs the scope extra (bokeh)")
    proc = subprocess.Popen(
        [sys.executable, "-m", "hil", "scope", str(tmp_path), "--port", "0"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        assert proc.stdout.readline().startswith("scope: http://127.0.0.1:")
        proc.send_signal(signal.SIGINT)
        assert proc.wait(120) == 0
        assert "Traceback" not in proc.stderr.read()
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
