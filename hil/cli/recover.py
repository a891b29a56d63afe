"""``hil recover DIR``: a run whose process was killed made into a normal run
(hil.run.recover); ``hil report`` does the same itself before it plots."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from hil.errors import ConfigError


def read_summary(run_dir: Path) -> dict[str, Any]:
    """summary.json of ``run_dir``, or one line saying why not."""
    if not run_dir.is_dir():
        raise ConfigError(f"{run_dir}: no such run directory")
    path = run_dir / "summary.json"
    if not path.is_file():
        raise ConfigError(f"{run_dir}: not a run directory (no summary.json)")
    try:
        summary = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise ConfigError(f"{path}: cannot read: {exc}") from None
    if not isinstance(summary, dict):
        raise ConfigError(f"{path}: not a summary (a JSON object was expected)")
    return summary


def recover_if_killed(run_dir: Path, summary: dict[str, Any]) -> dict[str, Any]:
    """The summary, after recovery if it is a killed run's (printing one line then)."""
    from hil.record.notices import killed_line
    from hil.run.recover import is_killed_run, recover_run

    if not is_killed_run(summary):
        return summary
    try:
        summary = recover_run(run_dir, summary)
    except (KeyError, TypeError, ValueError, IndexError) as exc:  # a hand-edited summary
        raise ConfigError(f"{run_dir}/summary.json: not a running summary this version can "
                          f"recover ({type(exc).__name__}: {exc})") from None
    print(f"recovered {run_dir}: {killed_line(summary)}; {summary['killed']['signals']}")
    return summary


def cmd_recover(args: argparse.Namespace) -> int:
    from hil.run.recover import is_killed_run

    run_dir = Path(args.run_dir)
    summary = read_summary(run_dir)
    if not is_killed_run(summary):
        print(f"{run_dir}: nothing to recover (ended={summary.get('ended')})")
        return 0
    recover_if_killed(run_dir, summary)
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "recover", help="make a killed run's directory a normal run",
        description="A run whose process was killed outright (SIGKILL, the OOM killer, a "
                    "power cut) leaves summary.json saying ended=running and the rows on disk "
                    "(all but the last fraction of a second; .parquet/.mf4 as a raw spool). "
                    "This writes the final signals file, recomputes the metrics from the rows "
                    "kept and writes summary.json with ended=killed, exit_code 137 and when "
                    "it died. Refused while the run's process is alive; a complete run is "
                    "left alone. hil report does this itself on such a directory.")
    p.add_argument("run_dir", metavar="DIR", help="the run directory")
    p.set_defaults(func=cmd_recover)
