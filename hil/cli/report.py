"""``hil report DIR``: plots and report.md of a run directory (hil.record.report)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from hil.errors import ConfigError

FIGURES = ("angles.png", "errors.png", "torques.png", "hull.png", "timing.png")


def cmd_report(args: argparse.Namespace) -> int:
    from hil.record.report import markdown_summary, plot_run, signals_name
    from hil.record.signals_file import find_signals

    run_dir = Path(args.run_dir)
    if not run_dir.is_dir():
        raise ConfigError(f"{run_dir}: no such run directory")
    if not (run_dir / "summary.json").is_file():
        raise ConfigError(f"{run_dir}: not a run directory (no summary.json)")
    try:
        summary = json.loads((run_dir / "summary.json").read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise ConfigError(f"{run_dir}/summary.json: cannot read: {exc}") from None
    if find_signals(run_dir, signals_name(summary)) is None:
        raise ConfigError(f"{run_dir}: not a run directory (no signals.csv, .parquet or .mf4)")
    for name in (*FIGURES, "report.md"):  # an earlier report's figures must not linger
        (run_dir / name).unlink(missing_ok=True)
    written = plot_run(run_dir)
    (run_dir / "report.md").write_text(markdown_summary(run_dir))
    print(f"report: {run_dir / 'report.md'}, " + ", ".join(p.name for p in written))
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("report", help="plots and a markdown summary of a run directory",
                       description="Turn a run directory (hil sim / loop / run) into PNG plots "
                                   "(angles, errors, torques, hull motion, timing) and "
                                   "report.md; reads signals.csv, .parquet and .mf4.")
    p.add_argument("run_dir", metavar="DIR", help="the run directory")
    p.set_defaults(func=cmd_report)
