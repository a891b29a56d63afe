"""A scenario is one registry entry (hil/config/scenarios/): a scenario defined here, in
the test, runs through ``hil sim`` (its flag, its checks, its label) and a 2-case
``hil sweep`` without any other file knowing its name.

The scenario, ``turn``, holds the gun's inertial direction while the hull turns at a
constant yaw rate (a still pitch): the hull's yaw in signals.csv is then rate x t, an
independent check that the build reached the plant, and the sweep's rows must equal
``hil sim``'s metrics of the same cases (the batched engine's bound, 1e-9).
"""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

from hil.campaign.sweep.progress import Progress
from hil.cli.main import main
from hil.config import scenarios
from hil.config.scenarios import Field, Scenario, ScenarioKind, ScenarioSpec, window
from hil.controllers import HoldReference
from hil.errors import ConfigError
from hil.record.signals_file import read_signals
from plant.excitation import HullMotion

DURATION_S = 0.4


class Turn(ScenarioKind):
    name = "turn"
    help = "turn: hold 0 while the hull turns at a constant rate"
    fields = (Field("yaw_rate_rad_s", 0.05, "--yaw-rate-rad-s",
                    "hull yaw rate for --scenario turn (default: 0.05)", cli={"type": float}),)

    def check(self, spec: ScenarioSpec) -> None:
        if not abs(spec.yaw_rate_rad_s) <= 1.0:
            raise ConfigError(f"--yaw-rate-rad-s must be in [-1, 1], got {spec.yaw_rate_rad_s}")

    def label(self, spec: ScenarioSpec) -> str:
        return f"turn-{spec.yaw_rate_rad_s:g}rad_s"

    def build(self, spec: ScenarioSpec, dt_s: float) -> Scenario:
        duration = spec.duration_s or 10.0
        t = np.arange(int(round(duration / dt_s)) + 3) * dt_s
        z = np.zeros_like(t)
        rate = np.full_like(t, spec.yaw_rate_rad_s)
        hull = HullMotion(t, spec.yaw_rate_rad_s * t, rate, z, z, z, z, z)
        return Scenario(spec, duration, HoldReference(), hull, window(duration), None, None)


@pytest.fixture
def turn() -> Iterator[ScenarioKind]:
    k = scenarios.register(Turn())
    try:
        yield k
    finally:
        scenarios.unregister(k.name)


def quiet() -> Progress:
    import io

    return Progress(1, stream=io.StringIO(), tty=False)


def sim(tmp_path: Path, name: str, *extra: str) -> Path:
    out = tmp_path / name
    code = main(["sim", "--scenario", "turn", "--controller", "pid", "--duration-s",
                 str(DURATION_S), "--out", str(out), *extra])
    assert code == 0
    return out


def test_a_registered_scenario_runs_through_hil_sim(turn, tmp_path):
    out = sim(tmp_path, "turn", "--yaw-rate-rad-s", "0.2")
    summary = json.loads((out / "summary.json").read_text())
    assert summary["scenario"] == "turn-0.2rad_s"
    sig = read_signals(out / "signals.csv")
    assert len(sig["t_s"]) == round(DURATION_S * 1000)
    assert_allclose(sig["hull_yaw_rad"], 0.2 * sig["t_s"], atol=1e-12)
    assert np.all(sig["hull_pitch_rad"] == 0.0)


def test_its_flag_and_check_are_the_registry_s(turn, tmp_path, capsys):
    assert main(["sim", "--scenario", "step", "--yaw-rate-rad-s", "0.1",
                 "--out", str(tmp_path / "a")]) == 2
    assert main(["sim", "--scenario", "turn", "--road-class", "E",
                 "--out", str(tmp_path / "b")]) == 2
    assert main(["sim", "--scenario", "turn", "--yaw-rate-rad-s", "3",
                 "--out", str(tmp_path / "c")]) == 2
    err = capsys.readouterr().err.splitlines()
    assert err == [
        "hil: error: --yaw-rate-rad-s is for --scenario turn, not --scenario step "
        "(it would be ignored)",
        "hil: error: --road-class is for --scenario road, not --scenario turn "
        "(it would be ignored)",
        "hil: error: --yaw-rate-rad-s must be in [-1, 1], got 3.0"]


def test_a_scenario_not_registered_is_refused_in_one_line(tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["sim", "--scenario", "turn", "--out", str(tmp_path / "x")])
    assert exc.value.code == 2
    assert "invalid choice: 'turn'" in capsys.readouterr().err
    with pytest.raises(ConfigError, match="--scenario must be one of step, road, replay"):
        ScenarioSpec("turn")


def test_a_registered_scenario_runs_through_a_two_case_sweep(turn, tmp_path):
    from hil.campaign.sweep.campaign import run_sweep
    from hil.campaign.sweep.results import iter_rows
    from hil.campaign.sweep.spec import load_spec
    from hil.engine.executors import LocalExecutor

    spec_path = tmp_path / "turn.yaml"
    spec_path.write_text(
        "sweep: turn\n"
        f"fixed: {{scenario: turn, controller: pid, duration_s: {DURATION_S}}}\n"
        "grid:\n  seed: [0, 1]\n", encoding="utf-8")
    out = tmp_path / "sweep"
    with LocalExecutor(1) as ex:
        run_sweep(load_spec(spec_path), out, ex, figures=False, progress=quiet())
    rows = sorted(iter_rows(out / "results.csv"), key=lambda r: r["seed"])
    assert [(r["scenario"], r["seed"], r["ended"]) for r in rows] == [
        ("turn", 0, "completed"), ("turn", 1, "completed")]
    for r in rows:  # the field's default (0.05 rad/s), as hil sim takes it
        metrics = json.loads((sim(tmp_path, f"seed{r['seed']}", "--seed", str(r["seed"]))
                              / "summary.json").read_text())["metrics"]
        for ax in ("az", "el"):
            for key, v in metrics[ax].items():
                if isinstance(v, float):
                    assert_allclose(r[f"{ax}.{key}"], v, rtol=1e-9, atol=1e-12,
                                    err_msg=f"seed {r['seed']}: {ax}.{key}")
                else:
                    assert r[f"{ax}.{key}"] == v, f"seed {r['seed']}: {ax}.{key}"


def test_a_spec_holds_its_own_fields_only_and_survives_pickling():
    import pickle

    road = ScenarioSpec("road", road_class="E", seed=3, excitation_scale=2.0)
    assert road.options == {"road_class": "E", "speed_kmh": 20.0}  # replay's field dropped
    assert ScenarioSpec(**road.as_dict()) == road == pickle.loads(pickle.dumps(road))
    with pytest.raises(AttributeError):
        _ = ScenarioSpec("step").road_class
    with pytest.raises(TypeError, match="no scenario takes road_klass"):
        ScenarioSpec("road", road_klass="E")
