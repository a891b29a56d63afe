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


class _Tail:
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


def _read_text(path: Path) -> str:
    try:
        return path.read_bytes().decode(errors="replace")
    except FileNotFoundError:
        return ""


def follow(
    proc: subprocess.Popen,
    stdout_path: Path,
    stderr_path: Path,
    stream_stdout: Sink | None,
    stream_stderr: Sink | None,
    deadline: float,
    kill: Callable[[], None],
) -> tuple[bool, str, str]:
    """Wait for ``proc``, passing what it appends to the two files to the stream sinks.

    Past ``deadline`` (monotonic) call ``kill`` and reap it.  Returns (timed_out,
    stdout, stderr): whether it had to be killed, and the files' whole text.
    """
    tails = [_Tail(stdout_path, stream_stdout), _Tail(stderr_path, stream_stderr)]
    timed_out = False
    while True:
        try:
            proc.wait(timeout=0.1)
            break
        except subprocess.TimeoutExpired:
            pass
        for t in tails:
            t.poll()
        if time.monotonic() > deadline:
            kill()
            proc.wait()
            timed_out = True
            break
    for t in tails:
        t.poll()
    return timed_out, _read_text(stdout_path), _read_text(stderr_path)
