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
