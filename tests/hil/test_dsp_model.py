"""The DSP knows only its own model: the plant (a preset's ``plant:``, ``--mismatch``)
changes what the controllers face, never what they believe; and the exact meaning of
each mismatch factor, against hand-worked numbers."""

from __future__ import annotations

import dataclasses
import json
import math
import subprocess
import sys
import textwrap

import can
import numpy as np
import pytest

from hil.config import scenarios
from hil.config.mismatch import NOMINAL, Mismatch, apply_mismatch, parse_mismatch
from hil.config.preset import load_preset, with_mismatch
from hil.errors import ConfigError
from hil.loop.clock import FakeClock
from hil.run import dsp_child, factory
from hil.run.dsp import make_dsp
from plant import BENCH, PAPER, dynamics
from tests.controllers.meas import Meas
from tests.hil.fakes import run_fake_loop

ALL_THREE = "inertia=1.3,friction=2,unbalance=3"
# a measurement sequence that moves both axes and passes the step (t = 2 s) inside it
RNG = np.random.default_rng(11)
SEQ = [(1.95 + k * 1e-3, Meas(*(RNG.normal(scale=(0.05, 0.02, 0.1, 0.1)))))
       for k in range(200)]


def torques(preset, name: str, scenario_name: str = "step") -> list[tuple[float, float]]:
    sc = scenarios.build(scenarios.ScenarioSpec(scenario_name), preset.dt_s)
    c = factory.make_controller(preset, sc, name)
    c.reset()
    return [c.update(t, m) for t, m in SEQ]


def changed_plant_preset(tmp_path):
    """bench with a different plant: heavier bodies, more friction, another equilibrator."""
    path = tmp_path / "changed.yaml"
    bench = (load_preset("bench").path).read_text(encoding="utf-8")
    path.write_text(bench.replace("plant: {}", textwrap.dedent("""\
        plant:
          body: {m1_kg: 7000, m2_kg: 2500}
          friction: {az: {coulomb_nm: 1500, static_nm: 2000}}
          equilibrator: {unbalance: 0.2}
          sensors: {az: {gyro_bias_rad_s: 1.0e-4}}""")), encoding="utf-8")
    return load_preset(str(path))


@pytest.mark.parametrize("name", ["smc_rbf_paper", "smc_rbf", "smc", "pid"])
def test_changing_the_plant_does_not_change_the_controllers(tmp_path, name):
    bench = load_preset("bench")
    changed = changed_plant_preset(tmp_path)
    mismatched = with_mismatch(bench, ALL_THREE + ",lag=2,gyro_bias=3")
    assert changed.plant != bench.plant and mismatched.mismatch != NOMINAL  # the guard
    assert changed.model == bench.model == mismatched.model
    ref = torques(bench, name)
    assert torques(changed, name) == ref  # identical, not close
    assert torques(mismatched, name) == ref
    # ... while the plants the factory builds do differ
    sc = scenarios.build(scenarios.ScenarioSpec("step"), bench.dt_s)
    assert factory.make_plant(mismatched, sc).params != factory.make_plant(bench, sc).params


def test_a_model_section_does_change_the_controllers(tmp_path):
    path = tmp_path / "model.yaml"
    text = load_preset("bench").path.read_text(encoding="utf-8")
    assert "model: {base: bench}" in text
    path.write_text(text.replace("model: {base: bench}", "model: {base: bench, rotor_az_kg_m2: "
                                 "5000, gyro_bias_rad_s: [0, 0]}"), encoding="utf-8")
    p = load_preset(str(path))
    assert p.model.rotor_az_kg_m2 == 5000.0 and p.plant == load_preset("bench").plant
    assert torques(p, "smc_rbf") != torques(load_preset("bench"), "smc_rbf")


class Tripwire:
    """Stands in for the plant's parameters: any use of it fails the test."""

    def __getattr__(self, name: str):
        raise AssertionError(f"the DSP side read the plant's parameters (.{name})")

    def __eq__(self, other: object) -> bool:
        raise AssertionError("the DSP side compared the plant's parameters")

    __hash__ = None  # type: ignore[assignment]


@pytest.mark.parametrize("name", ["smc_rbf_paper", "smc_rbf", "smc", "pid"])
def test_the_dsp_side_never_reads_plant_truth(name):
    bench = load_preset("bench")
    blind = dataclasses.replace(bench, plant=Tripwire(), mismatch=Tripwire())
    sc = scenarios.build(scenarios.ScenarioSpec("step"), bench.dt_s)
    with can.Bus(interface="virtual", channel="dsp-model-tripwire") as bus:
        from hil.config.faults import FaultSpec

        dsp = make_dsp(bus, blind, sc, name, FakeClock(1000.0), FaultSpec(), None)
        assert [dsp.controller.update(t, m) for t, m in SEQ] == torques(bench, name)


def test_the_dsp_child_never_receives_the_mismatch(tmp_path):
    path = tmp_path / "mm.yaml"
    text = load_preset("bench").path.read_text(encoding="utf-8")
    path.write_text(text.replace("plant: {}", "plant: {}\nmismatch: {inertia: 0.7}"),
                    encoding="utf-8")
    preset = with_mismatch(load_preset(str(path)), ALL_THREE)
    assert preset.mismatch == Mismatch(inertia=1.3, friction=2.0, unbalance=3.0)
    from hil.config.bus_profile import load_bus_profile
    from hil.config.faults import FaultSpec

    sc = scenarios.build(scenarios.ScenarioSpec("step"), preset.dt_s)
    cfg = dsp_child.DspChildConfig.of(preset, sc, load_bus_profile("udp"), "smc_rbf",
                                      FaultSpec(), None, None)
    written = cfg.write(tmp_path / "dsp_child.json").read_text(encoding="utf-8")
    assert "mismatch" not in written and "inertia" not in written
    rebuilt, _, _, _ = dsp_child.DspChildConfig.read(tmp_path / "dsp_child.json").rebuild()
    assert rebuilt.mismatch == NOMINAL  # the file's own section is dropped as well
    assert rebuilt.model == preset.model


def test_a_loop_over_the_bus_applies_the_mismatch_to_the_plant_only(tmp_path):
    """Lock-step in fake time with --mismatch equals the offline sim with it; the DSP's
    model (summary.json) is the nominal one."""
    from hil.run import sim

    spec = scenarios.ScenarioSpec(name="step", duration_s=2.3)
    bench = load_preset("bench")
    mm = parse_mismatch(ALL_THREE)
    summary, _ = run_fake_loop(tmp_path / "bus", scenario=spec, mode="lockstep",
                               preset_changes={"mismatch": mm})
    assert summary["mismatch"] == mm.as_dict()
    assert summary["dsp"]["model"] == bench.model.as_dict()
    off = sim.run_offline(dataclasses.replace(bench, mismatch=mm), scenarios.build(spec, 1e-3),
                          "smc_rbf", None, quantize_wire=True)
    nom = sim.run_offline(bench, scenarios.build(spec, 1e-3), "smc_rbf", None,
                          quantize_wire=True)
    from hil.record.signals_file import read_signals

    bus = read_signals(tmp_path / "bus" / "signals.csv")
    np.testing.assert_allclose(bus["theta_az_rad"], off.signals["theta_az_rad"], atol=1e-9)
    assert np.max(np.abs(off.signals["theta_az_rad"] - nom.signals["theta_az_rad"])) > 1e-4


# --------------------------------------------------------------------------- the factors
def inertia_with_rotors(p, q2: float) -> np.ndarray:
    """M(q) + diag(N²Jm, Jm·(2π/lead)²·r(q2)²) from the parameters, by hand."""
    el = p.actuator.el
    lk = el.linkage
    phi = lk.phi0_rad + q2
    r = lk.a_m * lk.b_m * math.sin(phi) / math.sqrt(lk.a_m**2 + lk.b_m**2
                                                    - 2 * lk.a_m * lk.b_m * math.cos(phi))
    jr = (p.actuator.az.gear_ratio**2 * p.actuator.az.rotor_inertia_kg_m2,
          el.rotor_inertia_kg_m2 * (2 * math.pi * r / el.lead_m) ** 2)
    return dynamics.mass_matrix([0.0, q2], p) + np.diag(jr)


@pytest.mark.parametrize("k", [0.7, 1.3])
def test_inertia_scales_every_inertia_and_keeps_the_static_gravity_moment(k):
    p = apply_mismatch(BENCH, Mismatch(inertia=k))
    for q2 in (-0.15, 0.0, 0.3):
        np.testing.assert_allclose(inertia_with_rotors(p, q2), k * inertia_with_rotors(BENCH, q2),
                                   rtol=1e-12)
        # static moment u·m2·g·l·cos q2 kept: 0.05·2088.15·9.8·2.56·cos q2
        np.testing.assert_allclose(dynamics.gravity([0, q2], p),
                                   [0.0, 0.05 * 2088.15 * 9.8 * 2.56 * math.cos(q2)], rtol=1e-12)
    assert p.equilibrator.unbalance == pytest.approx(0.05 / k)
    # the heave moment is the gun's: m2·l_cm per m/s² (spring equilibrator), k times nominal
    assert dynamics.coefficients(p).grav_mass == pytest.approx(k * 2088.15 * 2.56)
    assert p.friction == BENCH.friction and p.sensors == BENCH.sensors


def test_unbalance_friction_lag_gyro_bias_by_hand():
    p = apply_mismatch(BENCH, parse_mismatch("unbalance=3,friction=2,lag=2,gyro_bias=0.5"))
    g_nom = 0.05 * 2088.15 * 9.8 * 2.56
    np.testing.assert_allclose(dynamics.gravity([0, 0.2], p), [0, 3 * g_nom * math.cos(0.2)],
                               rtol=1e-12)
    for v in (-0.05, -1e-3, 0.0, 2e-3, 0.3):
        np.testing.assert_allclose(dynamics.friction([v, -v], p),
                                   2 * dynamics.friction([v, -v], BENCH), rtol=1e-12, atol=0)
    assert p.friction.az.stribeck_rad_s == BENCH.friction.az.stribeck_rad_s
    assert (p.actuator.az.lag_s, p.actuator.el.lag_s) == (3e-3, 3e-3)
    assert (p.sensors.az.gyro_bias_rad_s, p.sensors.el.gyro_bias_rad_s) == (1.2e-5, -1.2e-5)
    assert p.body == BENCH.body


def test_all_three_together_by_hand():
    p = apply_mismatch(BENCH, parse_mismatch(ALL_THREE))
    assert p.equilibrator.unbalance == pytest.approx(0.05 * 3 / 1.3)
    np.testing.assert_allclose(dynamics.gravity([0, 0.0], p), [0, 3 * 0.05 * 2088.15 * 9.8
                                                               * 2.56], rtol=1e-12)


def test_a_plant_without_equilibrator_gets_a_spring_when_the_moment_must_change():
    p = apply_mismatch(PAPER, Mismatch(inertia=2.0))  # keep ½m2·g·R2 with twice the mass
    assert p.equilibrator.enabled and p.equilibrator.kind == "spring"
    np.testing.assert_allclose(dynamics.gravity([0, 0.1], p), dynamics.gravity([0, 0.1], PAPER),
                               rtol=1e-12)
    with pytest.raises(ConfigError, match=r"^--mismatch unbalance / inertia = 1 / 0.5 leaves"):
        apply_mismatch(PAPER, Mismatch(inertia=0.5))  # would need the gun pushed down
    assert apply_mismatch(PAPER, NOMINAL) is PAPER


@pytest.mark.parametrize(("spec", "msg"), [
    ("inertia=1.3,drag=2", r"^--mismatch drag is not a known key \(expected one of inertia, "
                           r"friction, unbalance, lag, gyro_bias\)$"),
    ("friction=-1", r"^--mismatch friction must be in \(0, 1e\+06\) \(a factor on the plant\), "
                    r"got -1.0$"),
    ("lag=abc", r"^--mismatch lag must be a number, got 'abc'$"),
    ("lag=1e7", r"^--mismatch lag must be in \(0, 1e\+06\) \(a factor on the plant\), got "
                r"10000000.0$"),
    ("inertia", r"^--mismatch inertia must be given as inertia=value, got 'inertia'$"),
])
def test_parse_errors_name_the_key(spec, msg):
    with pytest.raises(ConfigError, match=msg):
        parse_mismatch(spec)


def test_mismatch_yaml_file_and_preset_section(tmp_path):
    f = tmp_path / "m.yaml"
    f.write_text("inertia: 1.3\nfriction: 2\n", encoding="utf-8")
    assert parse_mismatch(str(f)) == Mismatch(inertia=1.3, friction=2.0)
    f.write_text("inertai: 1.3\n", encoding="utf-8")
    with pytest.raises(ConfigError, match=r"m\.yaml: mismatch\.inertai is not a known key "
                                          r"\(expected one of inertia, friction, "):
        parse_mismatch(str(f))
    bad = tmp_path / "bad.yaml"
    bad.write_text(load_preset("bench").path.read_text(encoding="utf-8").replace(
        "plant: {}", "plant: {}\nmismatch: {unbalance: 30}"), encoding="utf-8")
    with pytest.raises(ConfigError, match=r"bad\.yaml: mismatch unbalance / inertia"):
        load_preset(str(bad))


def test_cli_reports_the_mismatch_and_refuses_a_bad_one(tmp_path):
    run = [sys.executable, "-m", "hil", "sim", "--duration-s", "0.2", "--out"]
    ok = subprocess.run(run + [str(tmp_path / "ok"), "--mismatch", ALL_THREE],
                        capture_output=True, text=True, timeout=120)
    assert ok.returncode == 0, ok.stderr
    summary = json.loads((tmp_path / "ok" / "summary.json").read_text(encoding="utf-8"))
    assert summary["mismatch"] == {"inertia": 1.3, "friction": 2.0, "unbalance": 3.0,
                                   "lag": 1.0, "gyro_bias": 1.0}
    assert summary["dsp_model"] == load_preset("bench").model.as_dict()
    bad = subprocess.run(run + [str(tmp_path / "bad"), "--mismatch", "inertia=0"],
                         capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2
    assert bad.stderr.strip().splitlines() == [
        "hil: error: --mismatch inertia must be in (0, 1e+06) (a factor on the plant), got 0.0"]
