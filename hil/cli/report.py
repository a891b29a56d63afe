"""``hil report DIR``: plots and report.md of a run directory (hil.record.report)."""

from __future__ import annotations

import argparse
from pathlib import Path

from hil.errors import ConfigError
from hil.record.report import markdown_summary, plot_run


def cmd_report(args: argparse.Namespace) -> int:
    run_dir = Path(args.run_dir)
    for name in ("signals.csv", "summary.json"):
        if not (run_dir / name).is_file():
            raise ConfigError(f"{run_dir}: not a run directory (no {name})")
    written = plot_run(run_dir)
    (run_dir / "report.md").write_text(markdown_summary(run_dir))
    print(f"report: {run_dir / 'report.md'}, " + ", ".join(p.name for p in written))
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("report", help="plots and a markdown summary of a run directory",
                       description="Turn a run directory (hil sim / loop / run) into PNG plots "
                                   "(angles, errors, torques, timing) and report.md.")
    p.add_argument("run_dir", metavar="DIR", help="the run directory")
    p.set_defaults(func=cmd_report)
