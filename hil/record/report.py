"""``hil report DIR``: plots and a short markdown summary of a run directory.

Writes into DIR: ``angles.png`` (reference and inertial angle per axis), ``errors.png``
(stabilisation error per axis in mrad, over the run and zoomed on Eq. 17's window, the
summary's ``window_s``, where mu_theta is taken), ``torques.png`` (commanded dashed,
applied solid), ``hull.png`` (the hull motion that drove the run: replay and road, with
what the rebasing to 0 subtracted), ``timing.png`` (histograms of tick-start lateness and
command round trip with the deadline marked, in us, ms or s by their range, bridge runs
only) and ``report.md``. Every figure is titled with the run, preset, scenario and
controller, and a cut-off run's with the part recorded.

The signals file (any format, hil.record.signals_file) is read in chunks, twice: once for
the row count and the timing columns' range, once for the figures, which draw each
signal's envelope (min and max per bucket of rows, :data:`POINTS` buckets): memory is flat
whatever the run's length, and a spike of one tick still shows. A damaged file is read
around its bad lines (hil.record.formats.ReadNotes), which report.md and the console name
(hil.record.notices); a file with no readable row is one line, exit 2.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from hil.errors import ConfigError
from hil.record import findings
from hil.record.notices import no_rows_message, signals_notices
from hil.record.signals_file import ReadNotes, find_signals, iter_signals

AXES = (("az", "azimuth"), ("el", "elevation"))
POINTS = 4000  # buckets per trace
CHUNK_ROWS = 1 << 16  # rows read at a time (a whole number of buckets)
BINS = 100
PLOTTED = ("t_s", "ref_az_rad", "ref_el_rad", "theta_az_rad", "theta_el_rad", "err_az_rad",
           "err_el_rad", "tau_cmd_az_nm", "tau_cmd_el_nm", "tau_applied_az_nm",
           "tau_applied_el_nm")
HULL = ("hull_yaw_rad", "hull_pitch_rad")
TIMING = ("tick_late_us", "rtt_us")


def _plt() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


class Envelope:
    """Min and max of each column per bucket of ``bucket`` rows, fed chunk by chunk."""

    def __init__(self, bucket: int, names: tuple[str, ...]) -> None:
        self.bucket = bucket
        self.names = names
        self._t: list[np.ndarray] = []
        self._lo: dict[str, list[np.ndarray]] = {n: [] for n in names}
        self._hi: dict[str, list[np.ndarray]] = {n: [] for n in names}

    def add(self, chunk: dict[str, np.ndarray]) -> None:
        """A chunk whose length is a multiple of ``bucket`` (except the last)."""
        n = len(chunk["t_s"])
        starts = np.arange(0, n, self.bucket)
        self._t.append(chunk["t_s"][starts])
        for name in self.names:
            x = chunk[name]
            self._lo[name].append(np.fmin.reduceat(x, starts))
            self._hi[name].append(np.fmax.reduceat(x, starts))

    def trace(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """(t, x) that draws the envelope: min and max of each bucket in turn."""
        t = np.concatenate(self._t) if self._t else np.zeros(0)
        lo = np.concatenate(self._lo[name]) if self._t else np.zeros(0)
        hi = np.concatenate(self._hi[name]) if self._t else np.zeros(0)
        if self.bucket == 1:
            return t, lo
        return np.repeat(t, 2), np.column_stack([lo, hi]).ravel()


def signals_name(summary: dict[str, Any]) -> str | None:
    """The signals file a run wrote, as its summary names it (None for older runs)."""
    return summary.get("signals_file") or (summary.get("loop") or {}).get("signals_file")


def _title(run_dir: Path, summary: dict[str, Any], what: str) -> str:
    cut = _recorded(summary)
    return (f"{what}: run {run_dir.name}\npreset {summary.get('preset')}, scenario "
            f"{summary.get('scenario')}, controller {summary.get('controller')}, "
            f"{summary.get('mode', '')}" + (f"\n{cut.upper()}" if cut else ""))


def _recorded(summary: dict[str, Any]) -> str | None:
    """What part of a cut-off run was recorded ("recorded 0-3.2 s of 10 s, cut off"), None
    for a run that made every tick."""
    cut = summary.get("cut_off")
    if not cut:
        return None
    return f"recorded 0-{float(cut['at_s']):.4g} s of {float(cut['of_s']):g} s, cut off"


def _scan(path: Path,
          notes: ReadNotes) -> tuple[int, dict[str, tuple[float, float]], set[str]]:
    """Rows, (min, max) of the finite timing values, and the file's columns; what could
    not be read goes to ``notes``, and a file with no readable row is a ConfigError."""
    rows, ranges = 0, {n: (math.inf, -math.inf) for n in TIMING}
    have: set[str] = set()
    for chunk in iter_signals(path, chunk_rows=CHUNK_ROWS, columns=None, notes=notes):
        have = set(chunk)
        rows += len(chunk["t_s"])
        for n in TIMING:
            x = chunk[n][np.isfinite(chunk[n])]
            if x.size:
                lo, hi = ranges[n]
                ranges[n] = (min(lo, float(x.min())), max(hi, float(x.max())))
    if not rows:
        raise ConfigError(no_rows_message(path, notes))
    return rows, ranges, have


def _zoom_window_s(summary: dict[str, Any], t_end_s: float) -> tuple[float, float]:
    """The residual's window: Eq. 17's, where the metric mu_theta is taken (the summary's
    ``window_s``), so the plot shows what the figure measures; the whole run without one."""
    w = summary.get("window_s")
    if w and len(w) == 2 and float(w[1]) > float(w[0]):
        return float(w[0]), float(w[1])
    return 0.0, max(t_end_s, 1e-9)


def signals_path(run_dir: Path, summary: dict[str, Any]) -> Path:
    """The run's signals file, or one line saying there is none."""
    path = find_signals(run_dir, signals_name(summary))
    if path is None:
        raise ConfigError(f"{run_dir}: not a run directory (no signals.csv, .parquet or .mf4)")
    return path


def build_figures(run_dir: Path, notes: ReadNotes | None = None) -> dict[str, Any]:
    """The figures of ``run_dir`` as matplotlib Figures, by file name (not yet saved);
    ``notes`` gets what the signals file held (rows, lines it could not read)."""
    plt = _plt()
    run_dir = Path(run_dir)
    summary = json.loads((run_dir / "summary.json").read_text(encoding="utf-8"))
    path = signals_path(run_dir, summary)
    notes = notes if notes is not None else ReadNotes()
    rows, ranges, have = _scan(path, notes)
    bucket = max(1, math.ceil(rows / POINTS))
    hull = tuple(n for n in HULL if n in have)
    env = Envelope(bucket, tuple(n for n in PLOTTED if n != "t_s") + hull)
    edges = {n: np.linspace(lo, hi if hi > lo else lo + 1.0, BINS + 1)
             for n, (lo, hi) in ranges.items() if math.isfinite(lo)}
    counts = {n: np.zeros(BINS, dtype=np.int64) for n in edges}
    hull_moves = False
    for chunk in iter_signals(path, chunk_rows=max(bucket, CHUNK_ROWS // bucket * bucket),
                              notes=ReadNotes()):  # the same bad lines skipped again
        env.add(chunk)
        for n in edges:
            x = chunk[n]
            counts[n] += np.histogram(x[np.isfinite(x)], bins=edges[n])[0]
        hull_moves = hull_moves or any(np.any(chunk[n] != 0) for n in hull)
    figs: dict[str, Any] = {}

    def two_panels(name: str, what: str, ylabel: str,
                   lines: list[tuple[str, float, str | None, dict[str, Any]]]) -> None:
        fig, axs = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
        for ax, (key, label) in zip(axs, AXES, strict=True):
            for column, scale, line_label, style in lines:
                t, x = env.trace(column.format(key=key))
                ax.plot(t, scale * x, label=line_label, **style)
            ax.set_ylabel(ylabel.format(label=label))
            ax.grid(alpha=0.3)
            if len(lines) > 1:
                ax.legend(loc="best")
        axs[-1].set_xlabel("t [s]")
        fig.suptitle(_title(run_dir, summary, what), fontsize=10)
        figs[name] = fig

    two_panels("angles.png", "Reference and inertial angle", "{label} [rad]",
               [("ref_{key}_rad", 1.0, "reference", {"color": "k", "ls": "--", "lw": 1}),
                ("theta_{key}_rad", 1.0, "inertial angle", {"color": "tab:blue", "lw": 1})])
    two_panels("torques.png", "Joint torque", "{label} [kN*m]",
               [("tau_cmd_{key}_nm", 1e-3, "commanded", {"color": "tab:orange", "ls": "--",
                                                          "lw": 1.2}),
                ("tau_applied_{key}_nm", 1e-3, "applied", {"color": "tab:blue", "lw": 0.8})])
    figs["errors.png"] = _errors_figure(plt, env, summary, _title(
        run_dir, summary, "Stabilisation error (reference - inertial angle)"))
    if hull and hull_moves:
        fig, axs = plt.subplots(2, 1, figsize=(8, 5), sharex=True)
        for ax, column, label in zip(axs, HULL, ("hull yaw", "hull pitch"), strict=True):
            t, x = env.trace(column)
            ax.plot(t, 1e3 * x, color="tab:green", lw=0.8)
            ax.set_ylabel(f"{label} [mrad]")
            ax.grid(alpha=0.3)
        axs[-1].set_xlabel("t [s]")
        figs["hull.png"] = _hull_figure(fig, run_dir, summary)
    if counts and (any(c.any() for c in counts.values())
                   and (ranges["tick_late_us"][1] > 0 or "rtt_us" in counts)):
        figs["timing.png"] = _timing_figure(plt, summary, edges, counts, _title(
            run_dir, summary, "Loop timing"))
    return figs


def _errors_figure(plt: Any, env: Envelope, summary: dict[str, Any], title: str) -> Any:
    """Per axis: the error over the recorded run, and zoomed on Eq. 17's window (where
    mu_theta is taken; the part of it recorded, for a cut-off run), both in mrad."""
    t_all, _ = env.trace("err_az_rad")
    t_end = float(t_all[-1]) if t_all.size else 0.0
    w0, w1 = _zoom_window_s(summary, t_end)
    recorded = _recorded(summary)
    fig, axs = plt.subplots(2, 2, figsize=(10, 6), gridspec_kw={"width_ratios": [1, 1]})
    for row, (key, label) in enumerate(AXES):
        t, x = env.trace(f"err_{key}_rad")
        full, zoom = axs[row]
        full.plot(t, 1e3 * x, color="tab:red", lw=0.8)
        full.set_ylabel(f"{label} error [mrad]")
        full.set_title(recorded or "whole run", fontsize=9)
        sel = (t >= w0) & (t <= w1)
        zoom.plot(t[sel], 1e3 * x[sel], color="tab:red", lw=0.8)
        zoom.set_ylabel(f"{label} residual [mrad]")
        shown = f"residual over mu_theta's window, {w0:g}-{w1:g} s"
        if not sel.any():
            shown += ": not recorded"
        elif recorded and t[sel][-1] < w1 - 1e-9:
            shown += f" (recorded to {float(t[sel][-1]):.4g} s)"
        zoom.set_title(shown, fontsize=9)
        zoom.ticklabel_format(axis="y", useOffset=False)
        zoom.set_xlim(w0, w1)
        y = 1e3 * x[sel]
        y = y[np.isfinite(y)]
        if y.size:
            lo, hi = float(y.min()), float(y.max())
            pad = 0.1 * (hi - lo) if hi > lo else max(abs(hi), 1e-6) * 0.1
            zoom.set_ylim(lo - pad, hi + pad)
        for ax in (full, zoom):
            ax.grid(alpha=0.3)
    for ax in axs[-1]:
        ax.set_xlabel("t [s]")
    fig.suptitle(title, fontsize=10)
    return fig


def _hull_figure(fig: Any, run_dir: Path, summary: dict[str, Any]) -> Any:
    """Titles the hull figure with its source and, per panel, what the rebasing to 0 at
    t = 0 subtracted (the summary's excitation.rebased_by_rad): the plotted attitude is the
    file's minus that offset (hil.config.scenarios)."""
    exc = summary.get("excitation") or {}
    src = exc.get("file") or summary.get("scenario")
    off = exc.get("rebased_by_rad") or {}
    for ax, channel in zip(fig.axes, ("yaw", "pitch"), strict=True):
        if channel in off:
            ax.set_title(f"rebased to 0 at t = 0: the file's {channel} minus "
                         f"{1e3 * float(off[channel]):.4g} mrad", fontsize=9)
    title = _title(run_dir, summary, f"Hull motion replayed ({src})")
    if off:
        said = ", ".join(f"{c} {1e3 * float(v):.4g} mrad" for c, v in off.items())
        title += f"\nattitude rebased to 0 at t = 0 (subtracted: {said})"
    fig.suptitle(title, fontsize=10)
    return fig


def _time_unit(max_us: float) -> tuple[str, float]:
    """The unit a lateness of up to ``max_us`` reads best in, and its factor from us: a
    4.3 s lateness is drawn as 4.3 s, not 4.3e6 us (nor as 0-4 with a "1e6" offset)."""
    if max_us >= 1e6:
        return "s", 1e-6
    if max_us >= 1e4:
        return "ms", 1e-3
    return "us", 1.0


def _timing_figure(plt: Any, summary: dict[str, Any], edges: dict[str, np.ndarray],
                   counts: dict[str, np.ndarray], title: str) -> Any:
    """Histograms of tick-start lateness and round trip, the deadline (one period) marked;
    each time axis in us, ms or s by its range, plain numbers (no offset, no 1eN)."""
    loop = summary.get("loop") or {}
    period_us = 1e6 / float(summary.get("rate_hz") or 1000.0)
    fig, axs = plt.subplots(1, 2, figsize=(10, 4))
    panels = (("tick_late_us", "tick start - deadline",
               f"overruns: {loop.get('overruns', 'n/a')} (a tick's work ending after the next "
               "deadline)", "next deadline"),
              ("rtt_us", "command round trip",
               f"commands late {loop.get('commands_late', 'n/a')}, missing "
               f"{loop.get('commands_missing', 'n/a')}", "deadline (one period)"))
    for ax, (name, xlabel, subtitle, marker) in zip(axs, panels, strict=True):
        top = float(np.max(np.abs(edges[name]))) if name in edges else 0.0
        unit, k = _time_unit(max(top, period_us))
        if name in counts and counts[name].any():
            ax.stairs(counts[name], k * edges[name], fill=True, color="tab:blue")
            ax.set_yscale("log")
        ax.axvline(k * period_us, color="tab:red", ls="--", lw=1.2,
                   label=f"{marker}: {k * period_us:g} {unit}")
        ax.ticklabel_format(axis="x", style="plain", useOffset=False)
        ax.set_xlabel(f"{xlabel} [{unit}]")
        ax.set_ylabel("ticks")
        ax.set_title(subtitle, fontsize=9)
        ax.legend(loc="upper right", fontsize=8)
        ax.grid(alpha=0.3)
    fig.suptitle(title, fontsize=10)
    return fig


def plot_run(run_dir: Path, notes: ReadNotes | None = None) -> list[Path]:
    """Write the figures of ``run_dir``; returns their paths (``notes``: build_figures)."""
    plt = _plt()
    written = []
    for name, fig in build_figures(run_dir, notes).items():
        path = Path(run_dir) / name
        fig.tight_layout()
        fig.savefig(path, dpi=110)
        plt.close(fig)
        written.append(path)
    return written


def markdown_summary(run_dir: Path, notes: ReadNotes | None = None) -> str:
    """report.md; ``notes`` (from :func:`plot_run`) puts what the recording lacks first."""
    summary = json.loads((run_dir / "summary.json").read_text())
    notices = []
    if notes is not None:
        notices = signals_notices(summary, signals_path(run_dir, summary), notes)
    lines = [
        f"# Run {run_dir.name}",
        "",
        *[f"> **{x}**" for x in notices],
        *([""] if notices else []),
        f"- mode: {summary.get('mode')}, preset: {summary.get('preset')}, scenario: "
        f"{summary.get('scenario')}, controller: {summary.get('controller')}",
        f"- ended: **{summary.get('ended', '?')}**" + (
            f" (exit code {summary['exit_code']})" if "exit_code" in summary else "") + (
            ": " + "; ".join(findings.ended_said(summary)) if findings.ended_said(summary)
            else ""),
        "",
        "| axis | settling [s] | overshoot [%] | peak torque [kN*m] | mu_theta [mrad] |",
        "|---|---|---|---|---|",
    ]
    for key, label in AXES:
        m = (summary.get("metrics") or {}).get(key) or {}
        lines.append(
            f"| {label} | {_fmt(m.get('settling_time_s'))} | {_fmt(m.get('overshoot'), 100)} | "
            f"{_fmt(m.get('peak_torque_nm'), 1e-3)} | {_fmt(m.get('mean_abs_error_rad'), 1e3)} |"
        )
    found = findings.all_lines(summary)
    if found:
        lines += [""] + [f"- {x.strip()}" for x in found]
    loop = summary.get("loop") or {}
    if loop:
        late, rtt = loop.get("tick_late_us") or {}, loop.get("rtt_us") or {}
        lines += [
            "",
            f"- ticks {loop.get('ticks')}, overruns {loop.get('overruns')}, commands late "
            f"{loop.get('commands_late')}, missing {loop.get('commands_missing')}",
            f"- tick-start jitter p50/p99/p99.9/max: {_fmt(late.get('p50'))} / "
            f"{_fmt(late.get('p99'))} / {_fmt(late.get('p99.9'))} / {_fmt(late.get('max'))} us",
            f"- command round trip p50/p99: {_fmt(rtt.get('p50'))} / {_fmt(rtt.get('p99'))} us",
            f"- rejected frames: {loop.get('rejected') or 'none'}; safe-state entries "
            f"{loop.get('safe_state_entries')}, first fault {loop.get('first_fault')}",
        ]
    lines.append("")
    for name in ("angles", "errors", "torques", "hull", "timing"):
        if (run_dir / f"{name}.png").exists():
            lines.append(f"![{name}]({name}.png)")
    return "\n".join(lines) + "\n"


def _fmt(v: Any, scale: float = 1.0) -> str:
    return "n/a" if v is None else f"{float(v) * scale:.4g}"
