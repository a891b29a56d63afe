"""A plant FMU that fails during a run (doStep returns fmi2Error; NaN outputs) ends the
run as a dying DSP does: safe state (zero torque), an event with the FMU's own message,
``ended: fault`` with cause ``plant_fmu`` at its plant time, every row made kept."""

from __future__ import annotations

import json

import numpy as np
import pytest

from hil.cli.main import main as hil
from hil.record.signals_file import read_signals
from tests.fmi import toy

pytest.importorskip("fmpy", reason="FMPy is not installed: pip install -e '.[fmi]'")

# (switches, what the cause says, the last row kept): with FAIL_AFTER=500 steps 0..499 are
# made and the step of tick 500 fails (its row, made before the step, is kept); with
# NAN_AFTER=500 the step of tick 499 gives NaN outputs (at t = 0.5 s): row 499 is the last.
# The cause is dated the start of the step that failed, the last row's time.
FAILURES = {
    "doStep-error": ({"FAIL_AFTER": "500"}, "toy: the solver diverged (injected)", 500),
    "nan-output": ({"NAN_AFTER": "500"}, "q_az_enc, q_el_enc, omega_az_gyro", 499),
}


@pytest.mark.parametrize("how", sorted(FAILURES))
def test_hil_sim_ends_on_a_failing_fmu_with_its_message(tmp_path, capsys, how):
    defines, said, last = FAILURES[how]
    fmu = toy.build(tmp_path, defines=defines)
    out = tmp_path / "run"
    assert hil(["sim", "--out", str(out), "--duration-s", "2", "--plant-fmu", str(fmu)]) == 1
    s = json.loads((out / "summary.json").read_text())
    assert s["ended"] == "fault" and s["exit_code"] == 1
    assert s["cause"]["kind"] == "plant_fmu" and said in s["cause"]["detail"]
    x = read_signals(out / "signals.csv")
    assert x["tick"][-1] == last and len(x["tick"]) == last + 1 == s["ticks"]
    assert s["cause"]["t_s"] == pytest.approx(last * 1e-3)
    assert np.isfinite(x["theta_el_rad"]).all()
    assert "plant FMU failed" in capsys.readouterr().out


@pytest.mark.parametrize("how", sorted(FAILURES))
@pytest.mark.parametrize("mode", ["realtime", "lockstep"])
def test_the_bridge_goes_safe_on_a_failing_fmu(tmp_path, mode, how):
    """Fake time (hil.testing.faketime): the FMU fails at tick 500, the plant side trips
    to the safe state with the FMU's message and keeps every row."""
    from hil.config import scenarios
    from hil.config.preset import load_preset
    from hil.fmi.plant_fmu import load_plant_fmu
    from hil.testing.faketime import run_fake

    defines, said, last = FAILURES[how]
    fmu = toy.build(tmp_path, defines=defines)
    preset = load_preset("bench")
    sc = scenarios.build(scenarios.ScenarioSpec(name="step", duration_s=2.0), preset.dt_s)
    src = load_plant_fmu(fmu, None, preset.dt_s)
    out = tmp_path / "run"
    s, _ = run_fake(preset, sc, out, mode=mode, plant_fmu=src)
    assert s["ended"] == "fault" and s["exit_code"] == 1
    assert s["cause"]["kind"] == "plant_fmu"
    assert s["cause"]["t_s"] == pytest.approx(last * 1e-3)
    assert said in s["cause"]["detail"]
    loop = s["loop"]
    assert loop["safe_state_entries"] == 1 and loop["first_fault"] == "plant_fmu"
    assert loop["safe_states"][0]["detail"].startswith("plant_fmu: ")
    events = [json.loads(line) for line in (out / "events.jsonl").read_text().splitlines()]
    assert any(e["kind"] == "plant_fmu" and said in e["detail"] for e in events)
    x = read_signals(out / "signals.csv")
    assert len(x["tick"]) == loop["rows_logged"] == last + 1  # none lost
    assert np.isfinite(x["theta_el_rad"]).all()
    assert loop["ticks"] == last  # the failed tick is not counted as stepped
