"""An FMU that cannot serve as the plant is refused in one line (exit 2, no traceback,
nothing written), naming what is missing; each with a purpose-built bad FMU (tests/fmi/toy.py
builds them from tests/fmi/c/toy_plant.c)."""

from __future__ import annotations

import builtins
import math
from pathlib import Path

import pytest

from hil.cli.main import main as hil
from tests.fmi import toy

pytest.importorskip("fmpy", reason="FMPy is not installed: pip install -e '.[fmi]'")


def refused(capsys: pytest.CaptureFixture[str], tmp_path: Path, *args: str,
            command: str = "sim") -> str:
    out = tmp_path / "run"
    assert hil([command, "--out", str(out), "--duration-s", "0.1", *args]) == 2
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("hil: error: "), err
    assert not out.exists()  # refused before the run directory is made
    return lines[0]


def test_the_good_toy_serves(tmp_path, capsys):
    """Guard: the toy the refusals start from runs, so each refusal is its one change."""
    fmu = toy.build(tmp_path)
    assert hil(["sim", "--out", str(tmp_path / "run"), "--duration-s", "0.2",
                "--plant-fmu", str(fmu)]) == 0


@pytest.mark.parametrize("command", ["sim", "loop", "run"])
def test_without_fmpy_the_flag_names_the_extra(tmp_path, capsys, monkeypatch, command):
    real = builtins.__import__

    def no_fmpy(name, *a, **k):
        if name == "fmpy" or name.startswith("fmpy."):
            raise ImportError("No module named 'fmpy'")
        return real(name, *a, **k)

    monkeypatch.setattr(builtins, "__import__", no_fmpy)
    extra = ("--bus", "virtual") if command == "run" else ()
    line = refused(capsys, tmp_path, "--plant-fmu", str(tmp_path / "x.fmu"), *extra,
                   command=command)
    assert "FMPy" in line and ".[fmi]" in line


def test_fmi_1_is_refused(tmp_path, capsys):
    fmu = toy.build(tmp_path, fmi_version="1.0", binary_dir=None)
    assert "FMI 1.0" in refused(capsys, tmp_path, "--plant-fmu", str(fmu))


def test_model_exchange_only_is_refused(tmp_path, capsys):
    fmu = toy.build(tmp_path, interface="me")
    assert "no co-simulation interface" in refused(capsys, tmp_path, "--plant-fmu", str(fmu))


def test_no_binary_for_this_platform_is_refused(tmp_path, capsys):
    fmu = toy.build(tmp_path, binary_dir="win64")
    line = refused(capsys, tmp_path, "--plant-fmu", str(fmu))
    assert "no binary for this platform" in line and "win64" in line


def test_a_port_it_lacks_is_named(tmp_path, capsys):
    fmu = toy.build(tmp_path, vars_=tuple(v for v in toy.PORTS if v.name != "omega_el_gyro"))
    line = refused(capsys, tmp_path, "--plant-fmu", str(fmu))
    assert "no variable 'omega_el_gyro' for the omega_el_gyro port" in line
    assert "--plant-map" in line


def test_a_causality_that_does_not_fit_is_refused(tmp_path, capsys):
    vars_ = tuple(toy.Var(v.name, v.vr, "input", v.unit) if v.name == "q_el_enc" else v
                  for v in toy.PORTS)
    line = refused(capsys, tmp_path, "--plant-fmu", str(toy.build(tmp_path, vars_=vars_)))
    assert "q_el_enc" in line and "causality 'input'" in line and "output" in line


def test_a_port_of_the_wrong_type_is_refused(tmp_path, capsys):
    vars_ = tuple(toy.Var(v.name, v.vr, v.causality, None, "Integer")
                  if v.name == "q_az_enc" else v for v in toy.PORTS)
    line = refused(capsys, tmp_path, "--plant-fmu", str(toy.build(tmp_path, vars_=vars_)))
    assert "q_az_enc" in line and "Integer" in line and "Real" in line


def test_an_unknown_unit_is_refused(tmp_path, capsys):
    fmu = toy.build(tmp_path, vars_=toy.with_units(toy.PORTS, {"theta_el": "furlong"}))
    line = refused(capsys, tmp_path, "--plant-fmu", str(fmu))
    assert "'furlong'" in line and "theta_el" in line


def test_a_unit_of_another_dimension_is_refused(tmp_path, capsys):
    fmu = toy.build(tmp_path, vars_=toy.with_units(toy.PORTS, {"q_az_enc": "m"}))
    line = refused(capsys, tmp_path, "--plant-fmu", str(fmu))
    assert "q_az_enc" in line and "not convertible to rad" in line


def test_a_step_the_fmu_refuses_is_refused_with_its_message(tmp_path, capsys):
    fmu = toy.build(tmp_path, defines={"STEP_S": "0.002"}, step_s=0.002)
    line = refused(capsys, tmp_path, "--plant-fmu", str(fmu))
    assert "refuses a step of 0.001 s" in line and "--rate-hz" in line
    assert "toy: step 0.001 s refused, it steps 0.002 s only" in line
    # at its own step it serves
    assert hil(["sim", "--out", str(tmp_path / "ok"), "--duration-s", "0.1", "--rate-hz",
                "500", "--plant-fmu", str(fmu)]) == 0


@pytest.mark.parametrize("what", ["no-file", "not-a-zip"])
def test_a_file_that_is_no_fmu_is_refused(tmp_path, capsys, what):
    f = tmp_path / "p.fmu"
    if what == "not-a-zip":
        f.write_text("hello")
    line = refused(capsys, tmp_path, "--plant-fmu", str(f))
    assert str(f) in line


def test_the_map_must_name_ports_and_come_with_the_fmu(tmp_path, capsys):
    fmu = toy.build(tmp_path)
    m = tmp_path / "map.yaml"
    m.write_text("q_az_encoder: Enc\n")
    line = refused(capsys, tmp_path, "--plant-fmu", str(fmu), "--plant-map", str(m))
    assert "'q_az_encoder' is no plant port" in line
    m.write_text("q_az_enc: null\n")
    assert "q_az_enc is required" in refused(capsys, tmp_path, "--plant-fmu", str(fmu),
                                             "--plant-map", str(m))
    m.write_text("q_az_enc: NoSuchVar\n")
    assert "no variable 'NoSuchVar' for the q_az_enc port (mapped by --plant-map)" in refused(
        capsys, tmp_path, "--plant-fmu", str(fmu), "--plant-map", str(m))
    assert "--plant-map is for --plant-fmu" in refused(capsys, tmp_path, "--plant-map", str(m))
    assert "--mismatch" in refused(capsys, tmp_path, "--plant-fmu", str(fmu), "--mismatch",
                                   "inertia=2")


def test_the_loop_and_run_refuse_as_sim_does(tmp_path, capsys):
    fmu = toy.build(tmp_path, interface="me")
    for command, extra in (("loop", ()), ("run", ("--bus", "virtual"))):
        line = refused(capsys, tmp_path, "--plant-fmu", str(fmu), *extra, command=command)
        assert "no co-simulation interface" in line


DEG_NAMES = {"tau_az_cmd": "Drive.TorqueAz", "tau_el_cmd": "Drive.TorqueEl",
             "q_az_enc": "Turret.Encoder", "q_el_enc": "Gun.Encoder",
             "omega_az_gyro": "Turret.Gyro", "omega_el_gyro": "Gun.Gyro",
             "theta_az": "Turret.Angle", "theta_el": "Gun.Angle"}
DEG_UNITS = {"q_az_enc": "deg", "q_el_enc": "deg", "omega_az_gyro": "deg/s",
             "omega_el_gyro": "deg/s", "theta_az": "deg", "theta_el": "deg"}


def test_degrees_are_converted_and_said(tmp_path):
    """A deg output mapped to a rad port is converted (the factor of its <BaseUnit>): the
    same toy in deg, renamed and mapped, gives the rad toy's outputs (to the last few bits:
    x * 180/pi * pi/180); the notes say so."""
    from hil.fmi.plant_fmu import load_plant_fmu

    rad = toy.build(tmp_path / "rad")
    vars_ = toy.renamed(toy.with_units(toy.PORTS, DEG_UNITS), DEG_NAMES)
    deg = toy.build(tmp_path / "deg", vars_=vars_, defines={"OUT_SCALE": repr(180 / math.pi)})
    m = tmp_path / "map.yaml"
    m.write_text("".join(f"{port}: {name}\n" for port, name in DEG_NAMES.items()))
    a = load_plant_fmu(rad, None, 1e-3)
    b = load_plant_fmu(deg, m, 1e-3)
    assert b.describe()["ports"]["q_el_enc"] == "Gun.Encoder"
    notes = b.describe()["notes"]
    assert any(n.startswith("theta_el = Gun.Angle: converted from deg to rad") for n in notes)
    assert not any("converted" in n for n in a.describe()["notes"])
    pa, pb = a.plant(1e-3, None), b.plant(1e-3, None)
    for k in range(2000):
        tau = (300.0 * math.sin(0.003 * k), -200.0 if k > 700 else 400.0)
        pa.step(*tau)
        pb.step(*tau)
        ta, tb, ma, mb = pa.truth(), pb.truth(), pa.measure(), pb.measure()
        for x, y in ((ta.theta_az_rad, tb.theta_az_rad), (ta.theta_el_rad, tb.theta_el_rad),
                     (ma.q_el_rad, mb.q_el_rad), (ma.omega_az_rad_s, mb.omega_az_rad_s)):
            assert y == pytest.approx(x, rel=1e-13, abs=1e-15)
    assert abs(pa.truth().theta_el_rad) > 1e-2  # it moved
    pa.close()
    pb.close()


def test_a_renamed_deg_fmu_runs_under_hil_sim(tmp_path):
    import json

    vars_ = toy.renamed(toy.with_units(toy.PORTS, DEG_UNITS), DEG_NAMES)
    deg = toy.build(tmp_path, vars_=vars_, defines={"OUT_SCALE": repr(180 / math.pi)})
    m = tmp_path / "map.yaml"
    m.write_text("".join(f"{port}: {name}\n" for port, name in DEG_NAMES.items()))
    out = tmp_path / "run"
    assert hil(["sim", "--out", str(out), "--duration-s", "0.5", "--plant-fmu", str(deg),
                "--plant-map", str(m)]) == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["plant_fmu"]["map"] == str(m) and s["ended"] == "completed"


def test_without_true_angles_the_metrics_say_what_they_used(tmp_path):
    import json

    vars_ = tuple(v for v in toy.PORTS if not v.name.startswith("theta_"))
    fmu = toy.build(tmp_path, vars_=vars_)
    out = tmp_path / "run"
    assert hil(["sim", "--out", str(out), "--duration-s", "0.5", "--plant-fmu", str(fmu)]) == 0
    s = json.loads((out / "summary.json").read_text())
    notes = s["plant_fmu"]["notes"]
    assert "theta_el: the FMU has no true angle; the metrics use the encoder q_el_enc + hull" \
        in notes
    assert s["plant_fmu"]["metrics_theta_from"] == {"az": "q_az_enc (encoder) + hull",
                                                    "el": "q_el_enc (encoder) + hull"}
    from hil.record.signals_file import read_signals

    x = read_signals(out / "signals.csv")
    assert (x["theta_el_rad"] == x["q_enc_el_rad"]).all()


def test_hull_inputs_are_fed_the_scenario_hull(tmp_path):
    """The toy with hull inputs adds the pitch it is fed to its gun angle: the recorded
    hull equals the built-in run's on the same road, and theta_el = q_el + hull pitch."""
    import json

    from hil.record.signals_file import read_signals

    fmu = toy.build(tmp_path, vars_=toy.PORTS + toy.HULL_INPUTS)
    road = ("--scenario", "road", "--road-class", "E", "--speed-kmh", "30", "--duration-s",
            "1")
    assert hil(["sim", "--out", str(tmp_path / "b"), *road]) == 0
    assert hil(["sim", "--out", str(tmp_path / "f"), *road, "--plant-fmu", str(fmu)]) == 0
    b = read_signals(tmp_path / "b" / "signals.csv")
    f = read_signals(tmp_path / "f" / "signals.csv")
    assert float(abs(b["hull_pitch_rad"]).max()) > 1e-4
    assert (f["hull_pitch_rad"] == b["hull_pitch_rad"]).all()
    import numpy as np

    np.testing.assert_allclose(f["theta_el_rad"], f["q_el_rad"] + f["hull_pitch_rad"],
                               rtol=0, atol=1e-15)
    assert float(abs(f["theta_el_rad"] - f["q_el_rad"]).max()) > 1e-4
    # without hull ports, the road is not applied, and the summary says so
    bare = toy.build(tmp_path / "bare")
    assert hil(["sim", "--out", str(tmp_path / "n"), *road, "--plant-fmu", str(bare)]) == 0
    notes = json.loads((tmp_path / "n" / "summary.json").read_text())["plant_fmu"]["notes"]
    assert any("no hull port: it is not applied" in n for n in notes)
    assert (read_signals(tmp_path / "n" / "signals.csv")["hull_pitch_rad"] == 0).all()
