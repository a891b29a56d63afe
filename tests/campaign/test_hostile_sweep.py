"""Issue 26, the sweep's inputs: an empty spec, a campaign too large to build, a dry run
that holds no case list, --workers below 1, --executor dask without dask, a distribution
numpy cannot draw from, a case whose plant is implausible. Each through the real command
line: one line on stderr, exit 2, the key words (tests/hil/hostile_cli.py)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from hil.cli.main import main
from tests.hil.hostile_cli import BENCH, REPO, one_line_error, write


def implausible_preset(tmp_path: Path, plant: str) -> Path:
    return write(tmp_path / "imp.yaml", BENCH.replace("plant: {}", f"plant: {plant}"))


SMOKE = str(REPO / "configs" / "sweeps" / "smoke.yaml")


@pytest.mark.parametrize("content, words", [
    ("", "the file is empty"),
    ("# nothing\n", "the file is empty"),
    ("{}\n", "the spec has no factors"),
    ("sweep: x\ndescription: nothing to vary\n", "the spec has no factors"),
    ("grid: {}\nsample:\n", "the spec has no factors"),
])
def test_an_empty_sweep_spec_is_refused(capsys, tmp_path, content, words):
    bad = write(tmp_path / "s.yaml", content)
    for extra in ([], ["--dry-run"]):
        line = one_line_error(capsys, "sweep", str(bad), "--out", str(tmp_path / "o"), *extra)
        assert f"{bad}: {words}" in line and "grid:, sample: or fixed:" in line
    assert not (tmp_path / "o").exists()  # refused before the campaign directory


@pytest.mark.parametrize("content, words", [
    ("sample:\n  n: 1000000000000\n  factors: {seed: {integers: [0, 10]}}\n",
     "sample.n is 1000000000000, more than a campaign's 5000000 cases"),
    ("grid: {controller: [pid, smc]}\n"
     "sample:\n  n: 3000000\n  factors: {seed: {integers: [0, 10]}}\n",
     "sample.n is 3000000 x 2 grid points = 6000000 cases"),
    ("grid:\n  seed: {range: [0, 1000000000000]}\n", "grid.seed.range has 1000000000000 levels"),
    ("grid:\n  speed_kmh: {linspace: [1, 100, 1000000000000]}\n",
     "grid.speed_kmh.linspace has 1000000000000 levels"),
    ("grid:\n  seed: {range: [0, 3000]}\n  rate_hz: {range: [1, 3000]}\n",
     "the grid expands to 8997000 cases"),
    ("grid:\n  seed: {range: [0, 10, 0]}\n", "step not 0"),
])
def test_a_sweep_too_large_is_refused_before_anything_is_allocated(capsys, tmp_path, content,
                                                                   words):
    import tracemalloc

    bad = write(tmp_path / "s.yaml", content)
    tracemalloc.start()
    try:
        line = one_line_error(capsys, "sweep", str(bad), "--dry-run")
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert str(bad) in line and words in line
    assert peak < 50e6  # refused on its counts: nothing of its size was built


def test_a_sweep_dry_run_holds_no_case_list(monkeypatch, capsys):
    """--dry-run counts the cases one at a time: it never asks for the whole list."""
    from hil.campaign.sweep import spec as spec_mod

    def no_list(self):  # noqa: ANN001, ANN202
        raise AssertionError("the dry run built the whole case list")

    monkeypatch.setattr(spec_mod.SweepSpec, "cases", no_list)
    monkeypatch.setattr(spec_mod.SweepSpec, "points", no_list)
    assert main(["sweep", SMOKE, "--dry-run", "--kernel", "numpy"]) == 0
    assert "60 cases (smc_rbf 20, smc 20, pid 20) in 12 chunks" in capsys.readouterr().out


def test_the_dry_run_counts_what_the_run_plans():
    """The streamed count of chunks is plan_chunks' for every grouping of the cases."""
    from hil.campaign.sweep import campaign
    from hil.campaign.sweep.spec import load_spec

    spec = load_spec(SMOKE)
    cases = spec.cases()
    for chunk_size in (1, 3, 7, 19, 20, 500):
        planned = campaign.plan_chunks(cases, chunk_size)
        sizes = {}
        for c in cases:
            key = campaign.group_key(c)
            sizes[key] = sizes.get(key, 0) + 1
        streamed = sum(-(-n // campaign._chunk_length(n, chunk_size)) for n in sizes.values())
        assert streamed == len(planned), chunk_size
        assert max(len(ch) for ch in planned) <= chunk_size


@pytest.mark.parametrize("workers", ["0", "-2"])
def test_sweep_workers_below_one_is_refused(capsys, tmp_path, workers):
    for extra in ([], ["--dry-run"]):
        line = one_line_error(capsys, "sweep", SMOKE, "--workers", workers, "--out",
                              str(tmp_path / "o"), *extra)
        assert f"--workers must be >= 1, got {workers}" in line
    assert not (tmp_path / "o").exists()


def test_sweep_scheduler_without_dask_is_refused_on_a_dry_run(capsys):
    line = one_line_error(capsys, "sweep", SMOKE, "--scheduler", "tcp://127.0.0.1:1",
                          "--dry-run")
    assert "--scheduler needs --executor dask" in line


HIDE_DASK = """
import importlib.abc, sys
class Hide(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in ("dask", "distributed"):
            raise ImportError(f"No module named {name!r} (hidden by the test)")
        return None
sys.meta_path.insert(0, Hide())
for m in [m for m in sys.modules if m.split(".")[0] in ("dask", "distributed")]:
    del sys.modules[m]
from hil.cli.main import main
sys.exit(main(sys.argv[1:]))
"""


@pytest.mark.parametrize("extra", [["--dry-run"], []])
def test_executor_dask_without_dask_says_the_extra_is_missing(tmp_path, extra):
    proc = subprocess.run([sys.executable, "-c", HIDE_DASK, "sweep", SMOKE, "--executor",
                           "dask", "--out", str(tmp_path / "o"), *extra],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr
    assert "--executor dask needs dask[distributed]: pip install -e '.[cluster]'" in proc.stderr
    assert not (tmp_path / "o").exists()


def test_a_sweep_case_that_makes_the_plant_implausible_is_refused(capsys, tmp_path):
    spec = write(tmp_path / "s.yaml", "grid:\n  mismatch.inertia: [1, 100]\n")
    line = one_line_error(capsys, "sweep", str(spec), "--dry-run")
    assert f"{spec}: case 1 (mismatch.inertia=100.0): plant.body.m1_kg" in line


def test_a_sweep_on_an_implausible_preset_is_refused_in_one_line(capsys, tmp_path):
    bad = implausible_preset(tmp_path, "{body: {m2_kg: 1}}")
    spec = write(tmp_path / "s.yaml", f"fixed: {{preset: {bad}}}\n")
    line = one_line_error(capsys, "sweep", str(spec), "--dry-run")
    assert f"{spec}: fixed.preset: {bad}: plant.body.m2_kg = 1 kg" in line


@pytest.mark.parametrize("dist, words", [
    ("integers: [0, 1000000000000000000000000000000]", "both within int64"),
    ("uniform: [0, .inf]", "of finite numbers"),
    ("uniform: [-1.0e+308, 1.0e+308]", "high - low finite"),
    ("normal: [0, .inf]", "of finite numbers"),
    ("loguniform: [1.0e-300, .inf]", "of finite numbers"),
])
def test_a_distribution_numpy_cannot_draw_from_is_one_line(capsys, tmp_path, dist, words):
    bad = write(tmp_path / "s.yaml", f"sample:\n  n: 3\n  factors:\n    seed: {{{dist}}}\n")
    line = one_line_error(capsys, "sweep", str(bad), "--dry-run")
    assert f"{bad}: sample.factors.seed." in line and words in line
