"""The viewer: ``python -m hil.live.view`` draws the live status on its stdout (a terminal).

It reads one JSON snapshot per line on stdin (hil.live.status writes them without
blocking), looking every POLL_S, and redraws a rich ``Live`` display in place with the
newest (``auto_refresh`` off: no thread of its own). Rendering costs
~0.4 ms a frame here (p99 several ms on this loaded 2-core machine), more than a 1 kHz
tick's slack, which is why it runs in this process and not in the loop's. It ends at the
end of its input, leaving the last status on the screen; SIGINT is the run's to handle
(the terminal sends it to the whole process group), so it is ignored here.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import signal
import sys
import time
from collections.abc import Iterator
from typing import Any

from hil.live.text import detail_lines, fraction, progress_text

BAR_WIDTH = 32
POLL_S = 0.1  # the input is looked at this often (the loop sends every 250 ms)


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
    p.add_argument("--ready-fd", type=int, default=None,
                   help="write one byte to this file descriptor once ready, and close it")
    args = p.parse_args(argv)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    from rich.console import Console
    from rich.live import Live

    renderable({"kind": "run", "t_s": 0.0, "total_s": 1.0, "ticks": 0})  # imports done
    if args.ready_fd is not None:
        with contextlib.suppress(OSError):
            os.write(args.ready_fd, b"1")
            os.close(args.ready_fd)

    console = Console(file=sys.stdout, force_terminal=True if args.force_terminal else None)
    live = Live(console=console, auto_refresh=False, redirect_stdout=False,
                redirect_stderr=False)
    started = False
    try:
        for snap in _snapshots(sys.stdin.fileno()):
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


def _snapshots(fd: int) -> Iterator[dict[str, Any]]:
    """The newest snapshot every POLL_S, until the end of the input.

    The pipe is polled, never waited on: a write that wakes a reader blocked in read()
    cost the writer (the loop) 0.1 ms p50 and up to 6 ms here, the kernel running the woken
    reader first; with the reader asleep in a timer, the same write took 27 us p50, 87 us
    max (400-byte writes every 50 ms, 40 of each, this loaded 2-core machine).
    """
    os.set_blocking(fd, False)
    pending = b""
    while True:
        time.sleep(POLL_S)
        ended = False
        try:
            while True:
                data = os.read(fd, 65536)
                if not data:
                    ended = True
                    break
                pending += data
        except BlockingIOError:
            pass
        *lines, pending = pending.split(b"\n")
        for raw in reversed(lines):  # the newest complete line
            try:
                yield json.loads(raw)
                break
            except ValueError:
                continue  # never expected (one writer, atomic lines); not worth a crash
        if ended:
            return


if __name__ == "__main__":
    sys.exit(main())
