"""docs/controllers.md's example, taken from the file as written, runs as a controller from
outside the package through hil sim, hil loop and hil sweep (module:Class on PYTHONPATH,
and as an entry point), and is what ran: its torques are the PD law's, recomputed here
from the recorded measurements."""

from __future__ import annotations

import csv
import importlib.util
import json
import os
import re
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from hil.config.preset import load_preset
from hil.record.signals_file import read_signals

ROOT = Path(__file__).resolve().parent.parent
DOC = ROOT / "docs" / "controllers.md"
NAME = "mypd:PdController"


def example_source() -> str:
    blocks = re.findall(r"^```python\n(.*?)^```", DOC.read_text(encoding="utf-8"), re.S | re.M)
    assert len(blocks) == 1, "docs/controllers.md has one complete python example"
    return blocks[0]


@pytest.fixture(scope="module")
def pydir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    d = tmp_path_factory.mktemp("outside")
    (d / "mypd.py").write_text(example_source(), encoding="utf-8")
    return d


def hil(path: Path | str, *args: str, timeout: float = 300) -> subprocess.CompletedProcess[str]:
    """``python -m hil ARGS`` with ``path`` (directories, os.pathsep-joined) on PYTHONPATH."""
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(
        [str(path), *filter(None, [os.environ.get("PYTHONPATH")])])}
    return subprocess.run([sys.executable, "-m", "hil", *args], capture_output=True,
                          text=True, timeout=timeout, env=env)


def example_gains(pydir: Path) -> Any:
    spec = importlib.util.spec_from_file_location("mypd_for_test", pydir / "mypd.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod  # dataclasses look their module up while defining
    try:
        spec.loader.exec_module(mod)
        return mod.PdGains()
    finally:
        del sys.modules[spec.name]


def pd_torques(sig: dict[str, np.ndarray], kp: tuple[float, float], kd: tuple[float, float],
               tau_max: tuple[float, float], bias: tuple[float, float]) -> np.ndarray:
    """The PD law by hand on the recorded measurements: theta = encoder at tick 0 plus the
    trapezoidal integral of the bias-corrected gyro; tau = clip(Kp e - Kd omega)."""
    out = []
    dt = np.diff(sig["t_s"])
    for i, ax in enumerate(("az", "el")):
        w = sig[f"omega_gyro_{ax}_rad_s"] - bias[i]
        theta = sig[f"q_enc_{ax}_rad"][0] + np.concatenate(
            [[0.0], np.cumsum(0.5 * dt * (w[:-1] + w[1:]))])
        tau = kp[i] * (sig[f"ref_{ax}_rad"] - theta) - kd[i] * w
        out.append(np.clip(tau, -tau_max[i], tau_max[i]))
    return np.stack(out, axis=1)


def test_the_example_runs_in_hil_sim_and_is_the_law_that_ran(pydir: Path, tmp_path: Path):
    g = example_gains(pydir)
    bias = load_preset("bench").model.gyro_bias_rad_s
    p = hil(pydir, "sim", "--controller", NAME, "--duration-s", "3", "--out",
            str(tmp_path / "sim"))
    assert p.returncode == 0, p.stderr
    summary = json.loads((tmp_path / "sim" / "summary.json").read_text())
    assert summary["ended"] == "completed" and summary["controller"] == NAME
    sig = read_signals(tmp_path / "sim" / "signals.csv")
    tau = np.stack([sig["tau_cmd_az_nm"], sig["tau_cmd_el_nm"]], axis=1)
    assert np.abs(tau).max() > 1e3  # the step at 2 s moved it
    np.testing.assert_allclose(tau, pd_torques(sig, g.Kp, g.Kd, g.tau_max_nm, bias),
                               rtol=0, atol=1e-6)

    # its gains from a preset: keyed by the name it was given, checked at load
    preset = yaml.safe_load((ROOT / "configs" / "presets" / "bench.yaml").read_text())
    preset["controllers"][NAME] = {"Kp": [1.0e6, 5.0e6], "Kd": 2.0e5}
    (tmp_path / "mine.yaml").write_text(yaml.safe_dump(preset))
    p = hil(pydir, "sim", "--controller", NAME, "--preset", str(tmp_path / "mine.yaml"),
            "--duration-s", "3", "--out", str(tmp_path / "sim2"))
    assert p.returncode == 0, p.stderr
    sig2 = read_signals(tmp_path / "sim2" / "signals.csv")
    tau2 = np.stack([sig2["tau_cmd_az_nm"], sig2["tau_cmd_el_nm"]], axis=1)
    np.testing.assert_allclose(
        tau2, pd_torques(sig2, (1.0e6, 5.0e6), (2.0e5, 2.0e5), g.tau_max_nm, bias),
        rtol=0, atol=1e-6)
    assert not np.allclose(tau2, tau)

    preset["controllers"][NAME] = {"Kp": [1.0, -1.0]}
    (tmp_path / "bad.yaml").write_text(yaml.safe_dump(preset))
    p = hil(pydir, "sim", "--controller", "pid", "--preset", str(tmp_path / "bad.yaml"),
            "--out", str(tmp_path / "sim3"))
    assert p.returncode == 2 and p.stderr.count("\n") == 1, p.stderr
    assert f"controllers.{NAME}.Kp[1] must be >= 0, got -1" in p.stderr


def test_the_example_runs_in_hil_loop_as_it_does_offline(pydir: Path, tmp_path: Path):
    p = hil(pydir, "loop", "--controller", NAME, "--mode", "lockstep", "--duration-s", "2.5",
            "--quiet", "--out", str(tmp_path / "loop"))
    assert p.returncode == 0, p.stderr
    summary = json.loads((tmp_path / "loop" / "summary.json").read_text())
    assert summary["ended"] == "completed" and summary["controller"] == NAME
    # lock-step over the bus is hil sim --quantize-wire (tests/hil/test_bridge_equivalence.py)
    p = hil(pydir, "sim", "--controller", NAME, "--quantize-wire", "--duration-s", "2.5",
            "--out", str(tmp_path / "sim"))
    assert p.returncode == 0, p.stderr
    bus = read_signals(tmp_path / "loop" / "signals.csv")
    ref = read_signals(tmp_path / "sim" / "signals.csv")
    assert len(bus["tick"]) == len(ref["tick"]) == 2500
    for col in ("tau_cmd_az_nm", "tau_cmd_el_nm"):
        assert np.abs(ref[col]).max() > 1e3, col
        np.testing.assert_allclose(bus[col], ref[col], rtol=0, atol=1e-6, err_msg=col)


def test_the_example_is_refused_by_the_c_dsp_in_one_line(pydir: Path, tmp_path: Path):
    for args in (("loop", "--dsp-impl", "c", "--out", str(tmp_path / "x")),
                 ("dsp", "--impl", "c", "--bus", "virtual")):
        p = hil(pydir, *args, "--controller", NAME)
        assert p.returncode == 2, p.stderr
        assert p.stderr.count("\n") == 1 and "Traceback" not in p.stderr, p.stderr
        assert f"controller {NAME} has no C port" in p.stderr, p.stderr
    assert not (tmp_path / "x").exists()


def test_the_example_runs_in_hil_sweep_on_the_scalar_loop(pydir: Path, tmp_path: Path):
    spec = tmp_path / "two.yaml"
    spec.write_text("sweep: two\nfixed: {scenario: step, duration_s: 3}\n"
                    f"grid:\n  controller: [pid, \"{NAME}\"]\n", encoding="utf-8")
    out = tmp_path / "sw"
    p = hil(pydir, "sweep", str(spec), "--out", str(out), "--workers", "1", "--no-figures")
    assert p.returncode == 0, p.stderr
    note = f"controller {NAME}: no C port, 1 case run one by one on the scalar loop"
    assert p.stdout.count(note) == 1, p.stdout
    assert json.loads((out / "campaign.json").read_text())["notes"] == [note]
    assert (out / "summary.md").read_text().count(note) == 1
    assert "## PD (example) (mypd:PdController): 1 cases" in (out / "summary.md").read_text()
    with open(out / "results.csv", newline="") as f:
        rows = {r["controller"]: r for r in csv.DictReader(f)}
    assert set(rows) == {"pid", NAME} and all(r["ended"] == "completed" for r in rows.values())
    # the sweep's row of the example is hil sim's run of it (same case, same loop)
    p = hil(pydir, "sim", "--controller", NAME, "--duration-s", "3", "--out",
            str(tmp_path / "sim"))
    assert p.returncode == 0, p.stderr
    metrics = json.loads((tmp_path / "sim" / "summary.json").read_text())["metrics"]
    for ax in ("az", "el"):
        mu = float(rows[NAME][f"{ax}.mean_abs_error_rad"])
        assert mu == pytest.approx(metrics[ax]["mean_abs_error_rad"], rel=1e-12)
        assert mu != pytest.approx(float(rows["pid"][f"{ax}.mean_abs_error_rad"]), rel=1e-3)


def test_the_example_as_an_entry_point(pydir: Path, tmp_path: Path):
    site = tmp_path / "site"
    dist = site / "mypd-1.0.dist-info"
    dist.mkdir(parents=True)
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: mypd\nVersion: 1.0\n")
    (dist / "entry_points.txt").write_text(f"[stabilizer_hil.controllers]\nmypd = {NAME}\n")
    env_dir = os.pathsep.join([str(site), str(pydir)])
    p = hil(env_dir, "sim", "--controller", "mypd", "--duration-s", "2.2", "--out",
            str(tmp_path / "ep"))
    assert p.returncode == 0, p.stderr
    assert json.loads((tmp_path / "ep" / "summary.json").read_text())["controller"] == "mypd"
    p = hil(env_dir, "sim", "--controller", "nope", "--out", str(tmp_path / "no"))
    assert p.returncode == 2 and p.stderr.count("\n") == 1, p.stderr
    assert "(installed: mypd)" in p.stderr and "module:Class" in p.stderr, p.stderr
