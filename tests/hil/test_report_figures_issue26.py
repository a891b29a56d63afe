"""The figures of ``hil report`` as issue 26 found them wanting, checked on the matplotlib
objects: the residual's unit, its window (the metric's own), a cut-off run said as such,
plain numbers on the timing axis, the replay's rebasing said on the hull figure."""

from __future__ import annotations

import csv
import json
import os
import signal
from pathlib import Path

import numpy as np
import pytest

from hil.config import scenarios
from hil.config.preset import load_preset
from hil.record.report import build_figures
from hil.run import sim
from hil.testing.faketime import run_fake

ROAD = Path(__file__).resolve().parents[2] / "configs" / "excitation" / "road_E_30kmh.csv"


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    import matplotlib.pyplot as plt

    plt.close("all")


@pytest.fixture(scope="module")
def step10(tmp_path_factory):
    out = tmp_path_factory.mktemp("fig26") / "step10"
    p = load_preset("bench")
    sc = scenarios.build(scenarios.ScenarioSpec("step", duration_s=10.0), p.dt_s)
    sim.run_offline(p, sc, "smc_rbf", out, keep_signals=False)
    return out


def _summary(run_dir: Path) -> dict:
    return json.loads((run_dir / "summary.json").read_text())


def test_every_error_panel_has_a_label_in_mrad(step10):
    for ax in build_figures(step10)["errors.png"].axes:
        assert ax.get_ylabel().endswith("[mrad]"), ax.get_ylabel()
    full_az, zoom_az, full_el, zoom_el = build_figures(step10)["errors.png"].axes
    assert "azimuth" in zoom_az.get_ylabel() and "elevation" in zoom_el.get_ylabel()


def test_the_zoom_is_the_window_of_mu_theta_not_the_settling_time(step10):
    s = _summary(step10)
    w0, w1 = s["window_s"]
    assert (w0, w1) == (6.0, 10.0)  # Eq. 17's window of a 10 s step run
    settle = max(s["metrics"][a]["settling_time_s"] for a in ("az", "el"))
    assert s["step"]["time_s"] + settle < w0  # the old zoom started on the step's tail
    _, zoom_az, _, zoom_el = build_figures(step10)["errors.png"].axes
    for zoom in (zoom_az, zoom_el):
        assert zoom.get_xlim() == pytest.approx((w0, w1))
        t = np.asarray(zoom.get_lines()[0].get_xdata())
        assert t.min() >= w0 - 1e-9 and t.max() <= w1 + 1e-9 and t.max() > w1 - 0.05
        assert "6-10 s" in zoom.get_title()


def test_a_completed_run_says_whole_run(step10):
    full = build_figures(step10)["errors.png"].axes[0]
    assert full.get_title() == "whole run"


def test_an_interrupted_run_says_what_part_was_recorded(tmp_path, monkeypatch):
    """SIGINT at tick 3000 of a 10 s run, through the run's own signal handling."""

    class Interrupted(sim.ClosedLoop):
        def tick(self, k):
            if k == 3000:
                os.kill(os.getpid(), signal.SIGINT)
            return super().tick(k)

    monkeypatch.setattr(sim, "ClosedLoop", Interrupted)
    p = load_preset("bench")
    sc = scenarios.build(scenarios.ScenarioSpec("step", duration_s=10.0), p.dt_s)
    sim.run_offline(p, sc, "pid", tmp_path, keep_signals=False)
    s = _summary(tmp_path)
    cut = s["cut_off"]
    assert s["ended"] == "interrupted" and cut and cut["at_s"] < 4.0
    figs = build_figures(tmp_path)
    full_az, zoom_az, _, _ = figs["errors.png"].axes
    assert "whole run" not in full_az.get_title()
    assert f"recorded 0-{cut['at_s']:.4g} s of 10 s" in full_az.get_title()
    assert "not recorded" in zoom_az.get_title()  # the 6-10 s window was never reached
    for name, fig in figs.items():
        assert "cut off" in fig.get_suptitle().lower(), name


def _stretch_lateness(run_dir: Path, top_us: float) -> None:
    """Rewrites signals.csv with tick-start lateness rising to ``top_us`` (a machine that
    took the time: 4.3 s behind, as issue 26 saw)."""
    path = run_dir / "signals.csv"
    with path.open(newline="") as f:
        rows = list(csv.reader(f))
    head = rows[0]
    i = head.index("tick_late_us")
    data = rows[1:]
    for k, row in enumerate(data):
        row[i] = repr(top_us * k / (len(data) - 1))
    with path.open("w", newline="") as f:
        csv.writer(f).writerows([head, *data])


def test_a_large_lateness_reads_in_plain_seconds_without_an_offset(tmp_path):
    p = load_preset("bench")
    sc = scenarios.build(scenarios.ScenarioSpec("step", duration_s=0.5), p.dt_s)
    run_fake(p, sc, tmp_path)
    _stretch_lateness(tmp_path, 4.3e6)
    fig = build_figures(tmp_path)["timing.png"]
    fig.canvas.draw()
    late, _ = fig.axes
    assert late.get_xlabel() == "tick start - deadline [s]"
    assert late.xaxis.get_offset_text().get_text() == ""
    labels = [t.get_text() for t in late.get_xticklabels() if t.get_text()]
    assert labels and all("e" not in x.lower() for x in labels), labels
    assert max(late.get_xlim()) == pytest.approx(4.3, rel=0.1)
    mark = [ln for ln in late.get_lines() if ln.get_linestyle() == "--"][0]
    assert list(mark.get_xdata()) == pytest.approx([1e-3, 1e-3])  # one period, in s


def test_a_small_lateness_stays_in_microseconds(tmp_path):
    p = load_preset("bench")
    sc = scenarios.build(scenarios.ScenarioSpec("step", duration_s=0.5), p.dt_s)
    run_fake(p, sc, tmp_path)
    fig = build_figures(tmp_path)["timing.png"]
    fig.canvas.draw()
    for ax in fig.axes:
        assert ax.get_xlabel().endswith("[us]")
        assert ax.xaxis.get_offset_text().get_text() == ""


def _first_row(path: Path) -> dict[str, float]:
    lines = [ln for ln in path.read_text().splitlines() if ln and not ln.startswith("#")]
    return dict(zip(lines[0].split(","), map(float, lines[1].split(",")), strict=True))


def test_the_hull_figure_says_what_the_rebasing_subtracted(tmp_path):
    p = load_preset("bench")
    sc = scenarios.build(scenarios.ScenarioSpec("replay", excitation_path=str(ROAD),
                                                duration_s=1.0), p.dt_s)
    sim.run_offline(p, sc, "pid", tmp_path, keep_signals=False)
    first = _first_row(ROAD)  # the file's attitude at t = 0, read here independently
    off = _summary(tmp_path)["excitation"]["rebased_by_rad"]
    assert set(off) == {"yaw", "pitch"}
    assert off["pitch"] == pytest.approx(first["pitch_rad"], rel=1e-9)
    assert off["yaw"] == pytest.approx(first["yaw_rad"], rel=1e-9)
    assert abs(off["pitch"]) > 9e-3  # 9.5 mrad on the shipped example: worth saying
    fig = build_figures(tmp_path)["hull.png"]
    yaw_ax, pitch_ax = fig.axes
    assert f"{1e3 * first['pitch_rad']:.4g} mrad" in pitch_ax.get_title()
    assert f"{1e3 * first['yaw_rad']:.4g} mrad" in yaw_ax.get_title()
    assert "rebased to 0 at t = 0" in fig.get_suptitle()
    # and the plotted pitch does start at 0: the file's minus the offset
    y = np.asarray(pitch_ax.get_lines()[0].get_ydata())
    assert abs(y[0]) < 0.1 * abs(1e3 * off["pitch"])
