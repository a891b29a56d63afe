"""hil report on a damaged or empty signals file (issue 26 items 3 and 4): it says what it
could read (rows, the first bad line and why) and plots that; where nothing is readable it
is one line on stderr, exit 2; never a traceback."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from hil.config import scenarios
from hil.config.preset import load_preset
from hil.errors import ConfigError
from hil.record.report import build_figures
from hil.record.signals_file import ReadNotes, iter_signals, read_signals
from hil.run import sim

HIL = [sys.executable, "-m", "hil"]


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    import matplotlib.pyplot as plt

    plt.close("all")


@pytest.fixture(scope="module")
def sound_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("damaged") / "sound"
    p = load_preset("bench")
    sc = scenarios.build(scenarios.ScenarioSpec("step", duration_s=1.0), p.dt_s)
    sim.run_offline(p, sc, "pid", out, keep_signals=False)
    return out


def _copy(sound_run: Path, tmp_path: Path) -> tuple[Path, list[str]]:
    out = tmp_path / "run"
    shutil.copytree(sound_run, out)
    return out, (out / "signals.csv").read_text().splitlines(keepends=True)


def _report(out: Path) -> subprocess.CompletedProcess:
    return subprocess.run([*HIL, "report", str(out)], capture_output=True, text=True,
                          timeout=300)


def _one_line_exit_2(proc: subprocess.CompletedProcess, *texts: str) -> str:
    assert proc.returncode == 2, (proc.returncode, proc.stderr)
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in proc.stderr, proc.stderr
    for text in texts:
        assert text in lines[0], lines[0]
    return lines[0]


def test_a_file_cut_mid_line_is_plotted_up_to_the_cut_and_the_cut_is_named(sound_run,
                                                                            tmp_path):
    out, lines = _copy(sound_run, tmp_path)
    rows = len(lines) - 1  # 1000
    (out / "signals.csv").write_text("".join(lines[:-1]) + lines[-1][:17])
    proc = _report(out)
    assert proc.returncode == 0 and "Traceback" not in proc.stderr, proc.stderr
    warn = [x for x in proc.stderr.splitlines() if "unreadable" in x]
    assert len(warn) == 1 and f"{rows - 1} rows read" in warn[0]
    assert f"line {rows + 1}: cut short" in warn[0]  # the header is line 1
    md = (out / "report.md").read_text()
    assert f"the first at line {rows + 1}: cut short" in md.split("| axis")[0]  # at the head
    assert f"{rows - 1} readable rows of the {rows} the summary's metrics" in md
    notes = ReadNotes()
    figs = build_figures(out, notes)
    assert notes.rows == rows - 1 and notes.bad_lines == 1
    t = figs["angles.png"].axes[0].get_lines()[0].get_xdata()
    assert t.max() == pytest.approx((rows - 2) * 1e-3)  # the last whole row is drawn


def test_text_in_a_number_column_skips_that_line_only(sound_run, tmp_path):
    out, lines = _copy(sound_run, tmp_path)
    parts = lines[500].split(",")  # line 501 of the file
    parts[4] = "oops"  # q_az_rad
    lines[500] = ",".join(parts)
    (out / "signals.csv").write_text("".join(lines))
    proc = _report(out)
    assert proc.returncode == 0, proc.stderr
    assert "line 501: column q_az_rad: 'oops' is not a number" in proc.stderr
    notes = ReadNotes()
    back = {k: [] for k in ("tick",)}
    for chunk in iter_signals(out / "signals.csv", chunk_rows=128, notes=notes):
        back["tick"].extend(chunk["tick"].tolist())
    assert notes.rows == 999 and 499 not in back["tick"] and len(back["tick"]) == 999


def test_without_notes_a_damaged_file_is_one_config_error_naming_the_line(sound_run,
                                                                          tmp_path):
    out, lines = _copy(sound_run, tmp_path)
    lines[7] = "1,2,3\n"
    (out / "signals.csv").write_text("".join(lines))
    with pytest.raises(ConfigError, match=r"signals.csv: line 8: 3 values, expected 24"):
        read_signals(out / "signals.csv")


@pytest.mark.parametrize(("content", "says"), [
    ("", "empty file (no header line)"),
    ("HEADER", "no rows (the file has its header only)"),
    ("HEADER+junk", "no readable rows: 2 line(s), none a row; the first at line 2"),
])
def test_a_file_with_nothing_readable_is_one_line_exit_2(sound_run, tmp_path, content, says):
    out, lines = _copy(sound_run, tmp_path)
    text = {"": "", "HEADER": lines[0], "HEADER+junk": lines[0] + "a,b\n\x00\x01\x02\n"}[content]
    (out / "signals.csv").write_text(text)
    _one_line_exit_2(_report(out), "hil: error:", says)
    assert not (out / "report.md").exists() and not (out / "angles.png").exists()


@pytest.mark.parametrize("name", ["signals.parquet", "signals.mf4"])
def test_a_damaged_binary_file_is_one_line_exit_2(sound_run, tmp_path, name):
    pytest.importorskip("pyarrow" if name.endswith("parquet") else "asammdf")
    out, _ = _copy(sound_run, tmp_path)
    (out / "signals.csv").unlink()
    (out / name).write_bytes(b"PAR1 not really" * 100)
    text = (out / "summary.json").read_text().replace('"signals.csv"', f'"{name}"')
    (out / "summary.json").write_text(text)
    _one_line_exit_2(_report(out), f"{name}: cannot read")
