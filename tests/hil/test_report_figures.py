"""The figures an engineer reads at a glance, checked on the matplotlib objects (titles,
axis limits, lines, styles), not on pixels."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

from hil.config import scenarios
from hil.config.preset import load_preset
from hil.record.report import build_figures, plot_run
from hil.run import sim
from hil.testing.faketime import run_fake

ROAD = Path(__file__).resolve().parents[2] / "configs" / "excitation" / "road_E_30kmh.csv"


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    import matplotlib.pyplot as plt

    plt.close("all")


def _titles(fig):
    return fig.get_suptitle()


def _styled(ax):
    return [(line.get_linestyle(), line.get_color()) for line in ax.get_lines()]


@pytest.fixture(scope="module")
def step_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("report") / "step-run"
    p = load_preset("bench")
    sc = scenarios.build(scenarios.ScenarioSpec("step", duration_s=6.0), p.dt_s)
    sim.run_offline(p, sc, "smc_rbf", out, keep_signals=False)
    return out


def test_every_figure_is_titled_with_run_preset_scenario_controller(step_run):
    figs = build_figures(step_run)
    assert {"angles.png", "errors.png", "torques.png"} <= set(figs)
    assert "timing.png" not in figs and "hull.png" not in figs  # offline, still hull
    for fig in figs.values():
        title = _titles(fig)
        for part in ("step-run", "preset bench", "scenario step", "controller smc_rbf"):
            assert part in title, (part, title)


def test_the_error_figure_zooms_on_the_residual_of_the_metrics_window(step_run):
    import json

    fig = build_figures(step_run)["errors.png"]
    axs = fig.axes
    assert len(axs) == 4  # per axis: the whole run, the residual
    summary = json.loads((step_run / "summary.json").read_text())
    for full, zoom in (axs[0:2], axs[2:4]):
        lo, hi = full.get_ylim()
        zlo, zhi = zoom.get_ylim()
        assert zoom.get_xlim() == pytest.approx(tuple(summary["window_s"]))
        assert (zhi - zlo) < 0.05 * (hi - lo)  # the step's scale does not hide the residual
        y = zoom.get_lines()[0].get_ydata()
        assert zlo <= float(np.min(y)) and float(np.max(y)) <= zhi


def test_no_trace_is_hidden_under_another(step_run):
    for name in ("angles.png", "torques.png"):
        fig = build_figures(step_run)[name]
        for ax in fig.axes:
            styles = _styled(ax)
            assert len(styles) == 2 and len(set(styles)) == 2, (name, styles)
            assert len({s for s, _ in styles}) == 2  # dashed over solid, not two solids


def test_the_timing_figure_marks_the_deadline_and_the_overruns(tmp_path):
    p = load_preset("bench")
    sc = scenarios.build(scenarios.ScenarioSpec("step", duration_s=0.5), p.dt_s)
    summary, _ = run_fake(p, sc, tmp_path)
    fig = build_figures(tmp_path)["timing.png"]
    late, rtt = fig.axes
    for ax in (late, rtt):
        marks = [line for line in ax.get_lines() if line.get_linestyle() == "--"]
        assert len(marks) == 1 and list(marks[0].get_xdata()) == [1000.0, 1000.0]
    assert late.get_title().startswith(f"overruns: {summary['loop']['overruns']}")
    assert "missing" in rtt.get_title()


@pytest.mark.parametrize("signals", [
    "signals.csv",
    pytest.param("signals.parquet", marks=pytest.mark.skipif(
        importlib.util.find_spec("pyarrow") is None, reason="parquet extra not installed")),
    pytest.param("signals.mf4", marks=pytest.mark.skipif(
        importlib.util.find_spec("asammdf") is None, reason="mdf extra not installed")),
])
def test_a_replay_plots_its_hull_motion_from_any_signals_format(tmp_path, signals):
    p = load_preset("bench")
    sc = scenarios.build(scenarios.ScenarioSpec("replay", excitation_path=str(ROAD),
                                                duration_s=2.0), p.dt_s)
    sim.run_offline(p, sc, "pid", tmp_path, signals_name=signals)
    fig = build_figures(tmp_path)["hull.png"]
    assert "road_E_30kmh.csv" in _titles(fig)
    yaw, pitch = fig.axes
    assert pitch.get_ylabel() == "hull pitch [mrad]"
    y = pitch.get_lines()[0].get_ydata()
    assert np.ptp(y) > 1.0  # mrad: the road moves the hull
    written = {q.name for q in plot_run(tmp_path)}
    assert "hull.png" in written


def test_long_runs_are_drawn_as_an_envelope_of_bounded_size(tmp_path, monkeypatch):
    from hil.record import report

    monkeypatch.setattr(report, "POINTS", 100)
    p = load_preset("bench")
    sc = scenarios.build(scenarios.ScenarioSpec("step", duration_s=3.0), p.dt_s)
    sim.run_offline(p, sc, "pid", tmp_path, keep_signals=False)
    fig = build_figures(tmp_path)["angles.png"]
    line = fig.axes[1].get_lines()[1]
    assert len(line.get_ydata()) == 2 * 100  # min and max of each of 100 buckets


def test_reproduction_figures_bars_linear_from_zero_with_values_and_distinct_traces(tmp_path):
    from hil.campaign import reproduce_figures
    from hil.campaign.paper_cases import CONTROLLERS, ROAD_CASES, Runs, road_label

    runs = Runs()
    runs.dt_s["bench"] = 1e-3
    t = np.arange(0, 3, 1e-3)
    sig = {"t_s": t, "ref_az_rad": 0.2 * (t > 2), "ref_el_rad": 0.1 * (t > 2)}
    for ax in ("az", "el"):
        for col in ("theta", "err", "tau_applied"):
            sig[f"{col}_{ax}_rad" if col != "tau_applied" else f"{col}_{ax}_nm"] = 0 * t
    mu = {"smc_rbf": 0.25e-3, "smc": 0.229e-3, "pid": 0.3e-3, "smc_rbf_paper": 0.271e-3}
    for c in mu:  # the bench preset's four (a built-in without gains there, adrc, is absent)
        assert c in CONTROLLERS
        runs.step_signals[("bench", c)] = sig  # identical traces: must still be told apart
        for road, v in ROAD_CASES:
            runs.metrics[("bench", road_label(road, v), c)] = {
                a: {"mean_abs_error_rad": mu[c]} for a in ("az", "el")}
    figs = {name: fig for name, (_, fig) in reproduce_figures.build_figures(runs).items()}
    bars = figs["bench_road_mu.png"]
    for ax in bars.axes:
        assert ax.get_yscale() == "linear" and ax.get_ylim()[0] == 0.0
        texts = {tx.get_text() for tx in ax.texts}
        assert {"0.25", "0.229", "0.3"} <= texts, texts
    step = figs["bench_step_el.png"]
    for ax in step.axes:  # one line style (dashes, marker, width) each: equal traces stay visible
        styles = [(ln.get_linestyle(), ln.get_marker(), ln.get_linewidth())
                  for ln in ax.get_lines()]
        assert len(set(styles)) == len(styles) >= 3, styles


def test_report_memory_is_flat_in_the_run_length(tmp_path, monkeypatch):
    import tracemalloc

    from hil.record import report

    monkeypatch.setattr(report, "POINTS", 100)
    monkeypatch.setattr(report, "CHUNK_ROWS", 500)
    p = load_preset("bench")
    peaks = {}
    for name, dur in (("short", 1.0), ("long", 10.0)):
        sc = scenarios.build(scenarios.ScenarioSpec("step", duration_s=dur), p.dt_s)
        sim.run_offline(p, sc, "pid", tmp_path / name, keep_signals=False)
    build_figures(tmp_path / "short")  # imports, font cache
    for name in ("short", "long"):
        import matplotlib.pyplot as plt

        plt.close("all")
        tracemalloc.start()
        build_figures(tmp_path / name)
        peaks[name] = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
    assert peaks["long"] <= 1.2 * peaks["short"], peaks


def test_a_signals_file_of_any_name_is_found_from_the_summary(tmp_path):
    p = load_preset("bench")
    sc = scenarios.build(scenarios.ScenarioSpec("step", duration_s=0.5), p.dt_s)
    sim.run_offline(p, sc, "pid", tmp_path, signals_name="signals.csv")
    (tmp_path / "signals.csv").rename(tmp_path / "bench-day-3.csv")
    import json

    summary = json.loads((tmp_path / "summary.json").read_text())
    summary["signals_file"] = "bench-day-3.csv"
    (tmp_path / "summary.json").write_text(json.dumps(summary))
    assert "angles.png" in build_figures(tmp_path)
