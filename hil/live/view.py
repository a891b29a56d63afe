"""The viewer: ``python -m hil.live.view`` draws the live status on its stdout (a terminal).

It reads one JSON snapshot per line on stdin (hil.live.status writes them without
blocking) and redraws a rich ``Live`` display in place for each, refreshing only when a
snapshot comes (``auto_refresh`` off: no thread of its own to wake). Rendering costs
~0.4 ms a frame here (p99 several ms on this loaded 2-core machine), more than a 1 kHz
tick's slack, which is why it runs in this process and not in the loop's. It ends at the
end of its input, leaving the last status on the screen; SIGINT is the run's to handle
(the terminal sends it to the whole process group), so it is ignored here.
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
from typing import Any

from hil.live.text import detail_lines, fraction, progress_text

BAR_WIDTH = 32


def renderable(snap: dict[str, Any]) -> Any:
    """The status of one snapshot: a progress bar with the elapsed of total, then lines."""
    from rich.console import Group
    from rich.progress_bar import ProgressBar
    from rich.table import Table
    from rich.text import Text

    head = Table.grid(padding=(0, 1))
    label = {"plant": "plant", "dsp": "dsp", "sim": "sim"}.get(snap.get("kind", ""), "run")
    head.add_row(Text(label, style="bold"),
                 ProgressBar(total=1000, completed=round(1000 * fraction(snap)),
                             width=BAR_WIDTH),
                 Text(f"{100 * fraction(snap):3.0f} %  {progress_text(snap)}"))
    lines = []
    for line in detail_lines(snap):
        style = "bold red" if "SAFE STATE" in line or "SAFE STOP" in line or "ERROR" in line \
            else None
        lines.append(Text("  " + line, style=style or ""))
    return Group(head, *lines)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m hil.live.view")
    p.add_argument("--force-terminal", action="store_true",
                   help="draw as on a terminal even if stdout is not one (the benchmark)")
    args = p.parse_args(argv)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    from rich.console import Console
    from rich.live import Live

    console = Console(file=sys.stdout, force_terminal=True if args.force_terminal else None)
    live = Live(console=console, auto_refresh=False, redirect_stdout=False,
                redirect_stderr=False)
    started = False
    try:
        for raw in sys.stdin:
            try:
                snap = json.loads(raw)
            except ValueError:
                continue  # never expected (one writer, atomic lines); not worth a crash
            if not started:
                live.start()
                started = True
            live.update(renderable(snap), refresh=True)
    except (BrokenPipeError, KeyboardInterrupt):
        return 0
    finally:
        if started:
            live.stop()
    return 0


if __name__ == "__main__":
    sys.exit(main())
