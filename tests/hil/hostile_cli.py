"""What the hostile-input tests share: run ``hil ARGV`` in process and hold its error to one
line (tests/hil/test_hostile_config.py, tests/campaign/test_hostile_sweep.py)."""

from __future__ import annotations

from pathlib import Path

import pytest

from hil.cli.main import main

REPO = Path(__file__).resolve().parents[2]
BENCH = (REPO / "configs" / "presets" / "bench.yaml").read_text(encoding="utf-8")


def one_line_error(capsys: pytest.CaptureFixture[str], *argv: str) -> str:
    """Run ``hil ARGV`` in process; assert exit 2 and one ``hil: error:`` line; return it."""
    code = main(list(argv))
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert code == 2, err
    assert len(lines) == 1, err
    assert lines[0].startswith("hil: error: "), lines[0]
    return lines[0]


def sim(capsys: pytest.CaptureFixture[str], tmp_path: Path, *argv: str) -> str:
    return one_line_error(capsys, "sim", "--duration-s", "0.01", "--out",
                          str(tmp_path / "out"), *argv)


def write(path: Path, data: str | bytes) -> Path:
    if isinstance(data, bytes):
        path.write_bytes(data)
    else:
        path.write_text(data, encoding="utf-8")
    return path
