"""Campaign files: what they expand to, and one line naming file and key when they are bad."""

from __future__ import annotations

import textwrap
from pathlib import Path

import pytest

from hil.campaign.sweep.spec import load_spec
from hil.cli.main import main
from hil.errors import ConfigError

REPO = Path(__file__).resolve().parents[2]


def write(tmp_path: Path, text: str, name: str = "s.yaml") -> Path:
    p = tmp_path / name
    p.write_text(textwrap.dedent(text), encoding="utf-8")
    return p


def test_grid_times_sample_in_written_order(tmp_path):
    spec = load_spec(write(tmp_path, """
        sweep: t
        fixed: {scenario: road, duration_s: 1}
        grid:
          controller: [pid, smc]
          seed: {range: [0, 3]}
        sample:
          n: 4
          seed: 9
          factors:
            mismatch.inertia: {uniform: [0.8, 1.2]}
            gyro_noise_scale: {choice: [0, 2]}
    """))
    assert spec.n_cases == 2 * 3 * 4
    cases = spec.cases()
    assert [c.index for c in cases] == list(range(24))
    assert [c.controller for c in cases[:12]] == ["pid"] * 12
    assert [c.seed for c in cases[:12]] == [0] * 4 + [1] * 4 + [2] * 4
    draws = [c.mismatch.inertia for c in cases[:4]]
    assert [c.mismatch.inertia for c in cases[4:8]] == draws  # the same draws per grid point
    assert all(0.8 <= d <= 1.2 for d in draws) and len(set(draws)) == 4
    assert {c.gyro_noise_scale for c in cases} <= {0.0, 2.0}
    assert all(c.scenario == "road" and c.duration_s == 1.0 for c in cases)
    assert cases[0].rate_hz == 1000.0 and cases[0].preset == "bench"  # the defaults
    assert len({c.key for c in cases}) == 24
    assert {"controller", "seed", "mismatch.inertia"} <= set(spec.varied)
    # the same file gives the same draws, so the same keys
    assert [c.key for c in load_spec(spec.path).cases()] == [c.key for c in cases]


def test_scenario_lengths_and_rates_are_resolved(tmp_path):
    spec = load_spec(write(tmp_path, f"""
        grid:
          scenario: [step, replay]
          rate_hz: [500, 2000]
        fixed:
          excitation: {REPO / "configs/excitation/road_E_30kmh.csv"}
    """))
    c = spec.cases()
    assert [x.duration_s for x in c[:2]] == [10.0, 10.0]
    assert c[2].duration_s > 0 and c[2].files_digest.count("/") == 1
    assert [x.ticks for x in c[:2]] == [5000, 20000]


BAD = {
    "unknown top key": ("grids: {}", "s.yaml: grids is not a known key"),
    "unknown factor": ("grid: {controler: [pid]}",
                       "grid.controler is not a known key (expected one of controller, preset"),
    "bad level": ("grid: {controller: [pid, smc, lqr]}",
                  "grid.controller[2] must be a controller that resolves, got 'lqr': not a "
                  "known controller; give a built-in (smc_rbf_paper, smc_rbf, smc, pid, adrc)"),
    "bad range": ("grid: {seed: {range: [0, 1.5]}}", "grid.seed.range must be [start, stop"),
    "empty levels": ("grid: {seed: []}", "grid.seed must have at least one level"),
    "negative speed": ("fixed: {speed_kmh: -3}", "fixed.speed_kmh must be > 0, got -3"),
    "twice": ("fixed: {seed: 1}\ngrid: {seed: [1, 2]}", "grid.seed is already given in fixed"),
    "sample n": ("sample: {seed: 1, factors: {seed: {integers: [0, 9]}}}",
                 "sample.n must be an integer >= 1, got None"),
    "bad distribution": ("sample: {n: 3, factors: {mismatch.lag: {gauss: [1, 0.1]}}}",
                         "sample.factors.mismatch.lag must be one of"),
    "bad bounds": ("sample: {n: 3, factors: {mismatch.lag: {uniform: [2, 1]}}}",
                   "sample.factors.mismatch.lag.uniform must be [low, high] with low <= high"),
    "bad draw": ("sample: {n: 50, seed: 2, factors: {mismatch.inertia: {normal: [0.1, 1]}}}",
                 "sample.factors.mismatch.inertia: draw"),
    "chunk size": ("chunk_size: 0", "chunk_size must be an integer >= 1, got 0"),
    "engine": ("engine: gpu", "engine must be one of batched, scalar, got 'gpu'"),
    "no preset": ("fixed: {preset: no_such}", "fixed.preset: "),
    "impossible case": ("fixed: {mismatch.unbalance: 30}",
                        "case 0 (mismatch.unbalance=30.0): mismatch unbalance / inertia = 30 / 1 "
                        "leaves a residual unbalance fraction 1.5"),
    "replay without file": ("fixed: {scenario: replay}",
                            "excitation must be a hull-motion CSV for scenario replay"),
    "yaml": ("grid: {seed: [1, 2}", "not valid YAML"),
}


@pytest.mark.parametrize("label", list(BAD))
def test_a_bad_spec_is_one_line_naming_file_and_key(tmp_path, capsys, label):
    text, expected = BAD[label]
    path = write(tmp_path, text + "\n")
    assert main(["sweep", str(path), "--dry-run"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    assert err.startswith(f"hil: error: {path}"), err
    assert expected in err, err


def test_a_missing_spec_file(tmp_path, capsys):
    assert main(["sweep", str(tmp_path / "nope.yaml")]) == 2
    assert "nope.yaml: no such sweep file" in capsys.readouterr().err
    with pytest.raises(ConfigError, match="no such sweep file"):
        load_spec(tmp_path / "nope.yaml")


def test_every_committed_spec_loads():
    specs = sorted((REPO / "configs" / "sweeps").glob("*.yaml"))
    assert specs
    for p in specs:
        spec = load_spec(p)
        assert spec.n_cases >= 1, p


def test_dry_run_prints_cases_and_time(tmp_path, capsys):
    path = write(tmp_path, """
        fixed: {duration_s: 0.2}
        grid: {controller: [pid, smc_rbf], seed: {range: [0, 5]}}
        chunk_size: 4
    """)
    assert main(["sweep", str(path), "--dry-run", "--workers", "2"]) == 0
    out = capsys.readouterr().out
    assert "10 cases (pid 5, smc_rbf 5) in 4 chunks, 2e+03 plant-steps" in out
    assert "estimated time: about" in out and "on 2 workers" in out
