"""Waiting for a process that writes its stdout/stderr to files, streaming them as they grow.

Both runners work this way: in the VM the guest writes into the 9p results share, on
the host the child writes into a temporary directory.
"""

from __future__ import annotations

import subprocess
import time
from collections.abc import Callable
from pathlib import Path

Sink = Callable[[str], None]


class Tail:
    """Reads what was appended to a file since last time."""

    def __init__(self, path: Path, sink: Sink | None):
        self.path, self.sink, self.pos = path, sink, 0

    def poll(self) -> None:
        if self.sink is None:
            return
        try:
            with open(self.path, "rb") as f:
                f.seek(self.pos)
                data = f.read()
        except FileNotFoundError:
            return
        if data:
            self.pos += len(data)
            self.sink(data.decode(errors="replace"))


def wait_streaming(
    proc: subprocess.Popen, tails: list, deadline: float, kill: Callable[[], None]
) -> bool:
    """Wait for ``proc`` while streaming its output tails; past ``deadline`` (monotonic)
    call ``kill`` and reap it. True when it had to be killed."""
    while True:
        try:
            proc.wait(timeout=0.1)
            return False
        except subprocess.TimeoutExpired:
            pass
        for t in tails:
            t.poll()
        if time.monotonic() > deadline:
            kill()
            proc.wait()
            return True


def read_text(path: Path) -> str:
    try:
        return path.read_bytes().decode(errors="replace")
    except FileNotFoundError:
        return ""
