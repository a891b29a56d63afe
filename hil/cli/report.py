"""``hil report DIR``: plots and report.md of a run directory (hil.record.report).

A killed run's directory (summary.json still says ``ended: running`` and its process is
gone) is recovered first, as ``hil recover`` does (hil.run.recover), and said so. A damaged
signals file is plotted as far as it reads, the unreadable lines named on stderr and at the
head of report.md; one with no readable row is one line, exit 2.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

FIGURES = ("angles.png", "errors.png", "torques.png", "hull.png", "timing.png")


def cmd_report(args: argparse.Namespace) -> int:
    from hil.cli.recover import read_summary, recover_if_killed
    from hil.record.notices import signals_notices
    from hil.record.report import markdown_summary, plot_run, signals_path
    from hil.record.signals_file import ReadNotes

    run_dir = Path(args.run_dir)
    summary = recover_if_killed(run_dir, read_summary(run_dir))
    path = signals_path(run_dir, summary)
    for name in (*FIGURES, "report.md"):  # an earlier report's figures must not linger
        (run_dir / name).unlink(missing_ok=True)
    notes = ReadNotes()
    written = plot_run(run_dir, notes)
    (run_dir / "report.md").write_text(markdown_summary(run_dir, notes))
    for line in signals_notices(summary, path, notes):
        print(f"hil: warning: {line}", file=sys.stderr)
    print(f"report: {run_dir / 'report.md'}, " + ", ".join(p.name for p in written))
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("report", help="plots and a markdown summary of a run directory",
                       description="Turn a run directory (hil sim / loop / run) into PNG plots "
                                   "(angles, errors, torques, hull motion, timing) and "
                                   "report.md; reads signals.csv, .parquet and .mf4. A killed "
                                   "run (summary.json says ended=running, its process gone) is "
                                   "recovered first, as hil recover does. A damaged signals "
                                   "file is plotted as far as it reads, the unreadable lines "
                                   "named; one with no readable row is an error (exit 2).")
    p.add_argument("run_dir", metavar="DIR", help="the run directory")
    p.set_defaults(func=cmd_report)
