"""A sweep spec with a ``mismatch`` factor, end to end (issue 22 item 6).

The factor is text ("nominal", "inertia=1.3,friction=2"); results.py once read it back as
a float, every journal line failed to parse and was dropped as if cut short, and the
campaign ended in "N cases have no result". Now the text column reads back as text, and a
complete journal line that cannot be read is refused with its line and column.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from hil.campaign.sweep import results
from hil.campaign.sweep.cases import check_factor
from hil.errors import ConfigError

SPEC = """\
sweep: mm
fixed: {scenario: road, road_class: E, speed_kmh: 30, duration_s: 0.3}
grid:
  controller: [pid]
  seed: {range: [0, 2]}
  mismatch: [nominal, "inertia=1.3,friction=2,unbalance=3"]
"""


def _sweep(tmp_path: Path) -> subprocess.CompletedProcess[str]:
    spec = tmp_path / "mm.yaml"
    spec.write_text(SPEC, encoding="utf-8")
    return subprocess.run([sys.executable, "-m", "hil", "sweep", str(spec), "--out",
                           str(tmp_path / "out"), "--workers", "1"],
                          capture_output=True, text=True, timeout=300)


def test_a_sweep_with_a_mismatch_factor_writes_every_row(tmp_path):
    done = _sweep(tmp_path)
    assert done.returncode == 0, done.stderr
    rows = list(results.iter_rows(tmp_path / "out" / "results.csv"))
    assert len(rows) == 4
    text = check_factor("mismatch", "inertia=1.3,friction=2,unbalance=3")
    assert isinstance(text, str) and text != "nominal"
    by = {(r["seed"], r["mismatch"]): r for r in rows}
    assert set(by) == {(s, m) for s in (0, 1) for m in ("nominal", text)}
    # the factor reached the plant: the mismatched plant's elevation error differs
    for seed in (0, 1):
        nominal = by[(seed, "nominal")]["el.mean_abs_error_rad"]
        mismatched = by[(seed, text)]["el.mean_abs_error_rad"]
        assert nominal != pytest.approx(mismatched, rel=1e-6)


def test_a_complete_journal_line_that_cannot_be_read_is_refused_with_its_place(tmp_path):
    assert _sweep(tmp_path).returncode == 0
    journal = tmp_path / "out" / results.JOURNAL
    lines = journal.read_text(encoding="utf-8").splitlines(keepends=True)
    cells = lines[2].split(",")
    cells[results.COLUMNS.index("seed")] = "one"
    lines[2] = ",".join(cells)
    journal.write_text("".join(lines), encoding="utf-8")
    with pytest.raises(ConfigError, match=r"journal\.csv:3: column seed \(int\) cannot be read"):
        results.Journal(tmp_path / "out").done()
