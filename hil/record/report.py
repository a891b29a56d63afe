"""``hil report DIR``: plots and a short markdown summary of a run directory.

Writes into DIR: ``angles.png`` (reference and inertial angle per axis), ``errors.png``
(stabilisation error), ``torques.png`` (commanded and applied), ``timing.png`` (histograms
of tick-start lateness and command round trip, bridge runs only) and ``report.md``.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from hil.record.signals_file import read_signals

AXES = (("az", "azimuth"), ("el", "elevation"))


def _plt() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_run(run_dir: Path) -> list[Path]:
    """Write the figures of ``run_dir``; returns their paths."""
    plt = _plt()
    sig = read_signals(run_dir / "signals.csv")
    t = sig["t_s"]
    written = []

    def save(fig: Any, name: str) -> None:
        path = run_dir / name
        fig.tight_layout()
        fig.savefig(path, dpi=110)
        plt.close(fig)
        written.append(path)

    # (file, y label, [(column pattern, scale, line label)]) per figure, one panel per axis
    figures = (
        ("angles.png", "{label} [rad]",
         [("ref_{key}_rad", 1.0, "reference"), ("theta_{key}_rad", 1.0, "inertial angle")]),
        ("errors.png", "{label} error [mrad]", [("err_{key}_rad", 1e3, None)]),
        ("torques.png", "{label} torque [kN*m]",
         [("tau_cmd_{key}_nm", 1e-3, "commanded"), ("tau_applied_{key}_nm", 1e-3, "applied")]),
    )
    for name, ylabel, lines in figures:
        fig, axs = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True)
        for ax, (key, label) in zip(axs, AXES, strict=True):
            for column, scale, line_label in lines:
                ax.plot(t, scale * sig[column.format(key=key)], lw=1, label=line_label)
            ax.set_ylabel(ylabel.format(label=label))
            ax.grid(alpha=0.3)
            if len(lines) > 1:
                ax.legend(loc="best")
        axs[-1].set_xlabel("t [s]")
        save(fig, name)

    late = sig["tick_late_us"]
    rtt = sig["rtt_us"][np.isfinite(sig["rtt_us"])]
    if np.any(late != 0) or len(rtt):
        fig, axs = plt.subplots(1, 2, figsize=(9, 3.5))
        for ax, data, label in ((axs[0], late, "tick start - deadline [us]"),
                                (axs[1], rtt, "command round trip [us]")):
            if len(data):
                ax.hist(data, bins=100, log=True)
            ax.set_xlabel(label)
            ax.set_ylabel("ticks")
            ax.grid(alpha=0.3)
        save(fig, "timing.png")
    return written


def markdown_summary(run_dir: Path) -> str:
    summary = json.loads((run_dir / "summary.json").read_text())
    lines = [
        f"# Run {run_dir.name}",
        "",
        f"- mode: {summary.get('mode')}, preset: {summary.get('preset')}, scenario: "
        f"{summary.get('scenario')}, controller: {summary.get('controller')}",
        f"- ended: **{summary.get('ended')}**" + (
            f" (exit code {summary['exit_code']})" if "exit_code" in summary else ""),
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
    lines += ["", "![angles](angles.png)", "![errors](errors.png)", "![torques](torques.png)"]
    if (run_dir / "timing.png").exists():
        lines.append("![timing](timing.png)")
    return "\n".join(lines) + "\n"


def _fmt(v: Any, scale: float = 1.0) -> str:
    return "n/a" if v is None else f"{float(v) * scale:.4g}"
