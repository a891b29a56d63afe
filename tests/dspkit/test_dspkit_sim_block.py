"""hil sim's compiled path (hil.dspkit.sim_block: the kit's C law and the C plant, a block
of ticks per call) against the tick-by-tick loop with the same C law on plant.Plant: every
signals column and the summary's plant counters and metrics identical to the bit, step and
road, the run directory included. Then --quantize-wire stays on the tick-by-tick loop."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from hil.config import scenarios
from hil.config.preset import load_preset
from hil.dspkit import sim_block
from hil.record.signals_file import read_signals
from hil.run import sim


def _scenario(name: str, dt_s: float) -> scenarios.Scenario:
    spec = (scenarios.ScenarioSpec("step") if name == "step"
            else scenarios.ScenarioSpec("road", road_class="E", speed_kmh=30.0))
    return scenarios.build(spec, dt_s)


def _tick_by_tick(monkeypatch: pytest.MonkeyPatch, *args: object, **kw: object) -> sim.SimResult:
    with monkeypatch.context() as m:
        m.setattr(sim_block, "available", lambda *a: False)
        return sim.run_offline(*args, **kw)  # type: ignore[arg-type]


@pytest.mark.usefixtures("built")
@pytest.mark.parametrize("preset_name", ["bench", "paper-literal"])
@pytest.mark.parametrize("scen", ["step", "road"])
def test_compiled_rows_equal_the_tick_loop(monkeypatch: pytest.MonkeyPatch, scen: str,
                                           preset_name: str) -> None:
    preset = load_preset(preset_name)
    sc = _scenario(scen, preset.dt_s)
    law = "smc_rbf" if preset_name == "bench" else "smc_rbf_paper"
    fast = sim.run_offline(preset, sc, law, None, dsp_impl="c")
    slow = _tick_by_tick(monkeypatch, preset, sc, law, None, dsp_impl="c")
    assert fast.summary["plant_impl"] == "c" and slow.summary["plant_impl"] == "python"
    assert fast.signals is not None and slow.signals is not None
    for name, col in slow.signals.items():
        assert np.array_equal(fast.signals[name], col, equal_nan=True), name
    for key in ("plant", "metrics", "ticks", "commands_clipped_by_controller"):
        assert fast.summary[key] == slow.summary[key], key
    if preset_name == "bench" and scen == "step":  # the clipping paths ran too
        assert slow.summary["commands_clipped_by_controller"] > 0


@pytest.mark.usefixtures("built")
def test_compiled_run_directory_equals_the_tick_loop(monkeypatch: pytest.MonkeyPatch,
                                                     tmp_path: Path) -> None:
    preset = load_preset("bench")
    sc = _scenario("step", preset.dt_s)
    sim.run_offline(preset, sc, "pid", tmp_path / "c", dsp_impl="c", keep_signals=False)
    _tick_by_tick(monkeypatch, preset, sc, "pid", tmp_path / "t", dsp_impl="c",
                  keep_signals=False)
    assert (tmp_path / "c" / "signals.csv").read_bytes() == (
        tmp_path / "t" / "signals.csv").read_bytes()
    a, b = read_signals(tmp_path / "c" / "signals.csv"), read_signals(tmp_path / "t" /
                                                                      "signals.csv")
    assert len(a["tick"]) == len(b["tick"]) == 10_000


@pytest.mark.usefixtures("built")
def test_quantize_wire_runs_tick_by_tick() -> None:
    preset = load_preset("bench")
    r = sim.run_offline(preset, _scenario("step", preset.dt_s), "pid", None, dsp_impl="c",
                        quantize_wire=True)
    assert r.summary["plant_impl"] == "python" and r.summary["dsp_impl"] == "c"
