"""Our FMU imported back as the plant gives the built-in plant's run (issue 23 item 3).

The FMU's gyros carry no noise (docs/fmi.md, Gyro noise), so the built-in plant it is held
against runs without gyro noise: the paper-literal preset (ideal sensors) as it is, and the
bench preset with its two gyro_noise_std_rad_s set to 0 (a preset file written here). With
its noise on, the bench runs differ (the guard: the comparison can fail).
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from hil.cli.main import main as hil
from hil.record.signals_file import read_signals

pytest.importorskip("fmpy", reason="FMPy is not installed: pip install -e '.[fmi]'")
if shutil.which("gcc") is None and shutil.which("cc") is None:  # pragma: no cover
    pytest.skip("no C compiler for the FMU's binary", allow_module_level=True)

BENCH = Path(__file__).resolve().parents[2] / "configs" / "presets" / "bench.yaml"


@pytest.fixture(scope="module")
def quiet_bench(tmp_path_factory: pytest.TempPathFactory) -> str:
    """configs/presets/bench.yaml, its gyros noise-free (everything else as it is)."""
    import yaml

    data = yaml.safe_load(BENCH.read_text())
    assert data["plant"] == {}  # the bench plant as plant_base has it
    data["preset"] = "bench-quiet"
    data["plant"] = {"sensors": {"az": {"gyro_noise_std_rad_s": 0.0},
                                 "el": {"gyro_noise_std_rad_s": 0.0}}}
    p = tmp_path_factory.mktemp("preset") / "bench-quiet.yaml"
    p.write_text(yaml.safe_dump(data))
    return str(p)


def sim(out: Path, *args: str) -> tuple[dict, dict]:
    assert hil(["sim", "--out", str(out), *args]) == 0
    return json.loads((out / "summary.json").read_text()), read_signals(out / "signals.csv")


def assert_same_run(a: tuple[dict, dict], b: tuple[dict, dict]) -> float:
    """Every recorded signal and mu_theta within 1e-9; returns the largest difference."""
    (sa, xa), (sb, xb) = a, b
    assert len(xa["tick"]) == len(xb["tick"]) > 0
    worst = 0.0
    for col, va in xa.items():
        vb = xb[col]
        assert np.array_equal(np.isnan(va), np.isnan(vb)), col
        ok = ~np.isnan(va)
        d = float(np.max(np.abs(va[ok] - vb[ok]))) if ok.any() else 0.0
        assert d <= 1e-9, f"{col}: {d}"
        worst = max(worst, d)
    for axis in ("az", "el"):
        ma = sa["metrics"][axis]["mean_abs_error_rad"]
        mb = sb["metrics"][axis]["mean_abs_error_rad"]
        assert abs(ma - mb) <= 1e-9, axis
    return worst


@pytest.mark.parametrize("fmi_version", ["2", "3"])
def test_hil_sim_with_our_fmu_equals_hil_sim(tmp_path, quiet_bench, fmi_version):
    fmu = tmp_path / "plant.fmu"
    assert hil(["fmu-export", str(fmu), "--preset", quiet_bench,
                "--fmi-version", fmi_version]) == 0
    run = ("--preset", quiet_bench, "--duration-s", "3")
    builtin = sim(tmp_path / "builtin", *run)
    imported = sim(tmp_path / "fmu", *run, "--plant-fmu", str(fmu))
    assert imported[0]["plant_impl"] == "fmu"
    assert imported[0]["plant_fmu"]["notes"] == []  # every port found, nothing converted
    assert assert_same_run(builtin, imported) == 0.0  # measured: equal to the bit
    assert np.max(np.abs(builtin[1]["theta_el_rad"])) > 1e-3  # the step was made


def test_a_road_run_with_our_fmu_equals_hil_sim(tmp_path):
    """The hull comes from the FMU's own table (exported from the same road)."""
    road = ("--scenario", "road", "--road-class", "E", "--speed-kmh", "30", "--seed", "3",
            "--duration-s", "1.5")
    fmu = tmp_path / "road.fmu"
    assert hil(["fmu-export", str(fmu), "--preset", "paper-literal", *road]) == 0
    run = ("--preset", "paper-literal", "--controller", "smc_rbf_paper", *road)
    builtin = sim(tmp_path / "builtin", *run)
    imported = sim(tmp_path / "fmu", *run, "--plant-fmu", str(fmu))
    assert_same_run(builtin, imported)
    assert np.max(np.abs(builtin[1]["hull_pitch_rad"])) > 1e-4  # the hull did move


def test_with_gyro_noise_the_builtin_run_differs(tmp_path):
    """Guard: the bench preset's noisy gyros make another run than the noise-free FMU."""
    fmu = tmp_path / "plant.fmu"
    assert hil(["fmu-export", str(fmu)]) == 0
    a = sim(tmp_path / "builtin", "--duration-s", "1")
    b = sim(tmp_path / "fmu", "--duration-s", "1", "--plant-fmu", str(fmu))
    assert np.max(np.abs(a[1]["omega_gyro_el_rad_s"] - b[1]["omega_gyro_el_rad_s"])) > 1e-5
    with pytest.raises(AssertionError):
        assert_same_run(a, b)


def test_lockstep_over_the_bus_with_the_fmu_equals_offline_with_it(tmp_path):
    from hil.config import scenarios
    from hil.config.preset import load_preset
    from hil.fmi.plant_fmu import load_plant_fmu
    from hil.run import sim as offline
    from hil.testing.faketime import run_fake

    fmu = tmp_path / "paper.fmu"
    assert hil(["fmu-export", str(fmu), "--preset", "paper-literal"]) == 0
    preset = load_preset("paper-literal")
    sc = scenarios.build(scenarios.ScenarioSpec(name="step", duration_s=2.5), preset.dt_s)
    src = load_plant_fmu(fmu, None, preset.dt_s)
    summary, _ = run_fake(preset, sc, tmp_path / "bus", controller="smc_rbf_paper",
                          mode="lockstep", plant_fmu=src)
    assert summary["ended"] == "completed" and summary["plant_fmu"]["file"] == str(fmu)
    bus = read_signals(tmp_path / "bus" / "signals.csv")
    ref = offline.run_offline(preset, sc, "smc_rbf_paper", None, quantize_wire=True,
                              plant_fmu=src).signals
    assert ref is not None and len(bus["tick"]) == len(ref["tick"]) == 2500
    # the plant's truth (the measured columns are recorded before the wire's rounding on
    # the bus, after it offline: tests/hil/test_bridge_equivalence.py compares these too)
    for col in ("theta_az_rad", "theta_el_rad", "q_az_rad", "q_el_rad", "tau_applied_el_nm"):
        np.testing.assert_allclose(bus[col], ref[col], rtol=0, atol=1e-9, err_msg=col)
    for col in ("tau_cmd_az_nm", "tau_cmd_el_nm"):
        np.testing.assert_allclose(bus[col], ref[col], rtol=0, atol=1e-6, err_msg=col)
    assert np.max(np.abs(bus["theta_el_rad"])) > 1e-3


def test_the_realtime_loop_in_fake_time_with_the_fmu_equals_lockstep(tmp_path):
    """The realtime loop steps the FMU plant on its deadlines (fake clock): every command
    on time, so it applies cmd(k) over [k, k+1] as lock-step does."""
    from hil.config import scenarios
    from hil.config.preset import load_preset
    from hil.fmi.plant_fmu import load_plant_fmu
    from hil.testing.faketime import run_fake

    fmu = tmp_path / "plant.fmu"
    assert hil(["fmu-export", str(fmu)]) == 0
    preset = load_preset("bench")
    sc = scenarios.build(scenarios.ScenarioSpec(name="step", duration_s=2.5), preset.dt_s)
    src = load_plant_fmu(fmu, None, preset.dt_s)
    rt, _ = run_fake(preset, sc, tmp_path / "rt", mode="realtime", plant_fmu=src)
    ls, _ = run_fake(preset, sc, tmp_path / "ls", mode="lockstep", plant_fmu=src)
    assert rt["ended"] == ls["ended"] == "completed"
    assert rt["loop"]["ticks"] == 2500 and rt["loop"]["safe_state_entries"] == 0
    assert rt["loop"]["commands_on_time"] == 2500
    a = read_signals(tmp_path / "rt" / "signals.csv")
    b = read_signals(tmp_path / "ls" / "signals.csv")
    np.testing.assert_array_equal(a["theta_el_rad"], b["theta_el_rad"])
    np.testing.assert_array_equal(a["tau_cmd_el_nm"], b["tau_cmd_el_nm"])
    assert np.max(np.abs(a["theta_el_rad"])) > 1e-3


def test_hil_loop_and_the_c_law_take_the_fmu_from_the_command_line(tmp_path):
    """hil loop --plant-fmu (lock-step, virtual bus) runs on the FMU; hil sim --dsp-impl c
    with it steps the FMU (not the compiled C plant) and equals the built-in run of the C
    law (the compiled path) on the noise-free preset."""
    fmu = tmp_path / "paper.fmu"
    assert hil(["fmu-export", str(fmu), "--preset", "paper-literal"]) == 0
    out = tmp_path / "loop"
    assert hil(["loop", "--mode", "lockstep", "--preset", "paper-literal", "--controller",
                "smc_rbf_paper", "--duration-s", "0.5", "--plant-fmu", str(fmu), "--quiet",
                "--out", str(out)]) == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["ended"] == "completed" and s["plant_fmu"]["file"] == str(fmu)
    assert s["plant_fmu"]["metrics_theta_from"] == {"az": "theta_az", "el": "theta_el"}
    run = ("--preset", "paper-literal", "--controller", "smc_rbf_paper", "--dsp-impl", "c",
           "--duration-s", "2.5")
    compiled = sim(tmp_path / "c", *run)
    imported = sim(tmp_path / "c-fmu", *run, "--plant-fmu", str(fmu))
    assert compiled[0]["plant_impl"] == "c" and imported[0]["plant_impl"] == "fmu"
    assert_same_run(compiled, imported)
