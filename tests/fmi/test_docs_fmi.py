"""docs/fmi.md: its FMPy example runs as written against an exported FMU, and its variable
tables list every port of the FMU with the unit the model description declares."""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from hil.cli.main import main as hil
from hil.fmi.variables import PORTS

DOC = Path(__file__).resolve().parents[2] / "docs" / "fmi.md"


def test_the_fmpy_example_runs_as_written(tmp_path, monkeypatch):
    pytest.importorskip("fmpy", reason="FMPy is not installed: pip install -e '.[fmi]'")
    if shutil.which("gcc") is None and shutil.which("cc") is None:  # pragma: no cover
        pytest.skip("no C compiler for the FMU's binary")
    blocks = re.findall(r"^```python\n(.*?)^```", DOC.read_text(encoding="utf-8"), re.S | re.M)
    assert len(blocks) == 1, "docs/fmi.md has one python example"
    monkeypatch.chdir(tmp_path)
    assert hil(["fmu-export", "plant.fmu"]) == 0
    (tmp_path / "example.py").write_text(blocks[0], encoding="utf-8")
    p = subprocess.run([sys.executable, "example.py"], capture_output=True, text=True,
                       timeout=300)
    assert p.returncode == 0, p.stderr
    assert re.search(r"theta_el at 2 s: -?\d+\.\d{6} rad", p.stdout), p.stdout


def test_the_variable_tables_are_the_fmus_ports():
    rows = {}
    for line in DOC.read_text(encoding="utf-8").splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) == 3 and cells[0].startswith("`"):
            for name in re.findall(r"`([a-z_]+)`", cells[0]):
                rows[name] = cells[1]
    for p in PORTS:
        assert p.name in rows, f"docs/fmi.md does not list {p.name}"
        assert rows[p.name] == (p.unit or "(Integer)"), p.name
