"""Start ``hil scope`` beside a run, as its own process, and learn its address.

For ``hil loop --scope`` / ``hil run --scope``: the scope reads the run directory only, so
the run's process carries nothing of it. :func:`start_scope` returns once the server
listens (it prints its address first thing), or raises ScopeStartError with what the scope
said.
"""

from __future__ import annotations

import subprocess
import sys
import threading
from dataclasses import dataclass
from pathlib import Path

from hil.errors import HilError

URL_PREFIX = "scope: "


class ScopeStartError(HilError):
    """The scope process did not come up (exit code 2: bokeh missing, a port taken)."""

    exit_code = 2


@dataclass
class ScopeProcess:
    process: subprocess.Popen[str]
    url: str

    def stop(self, timeout_s: float = 10.0) -> None:
        """End the scope (SIGTERM, then SIGKILL after ``timeout_s``)."""
        if self.process.poll() is None:
            self.process.terminate()
            try:
                self.process.wait(timeout_s)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()


def scope_command(run_dir: Path, port: int, host: str, window_s: float | None) -> list[str]:
    cmd = [sys.executable, "-m", "hil", "scope", str(run_dir), "--port", str(port),
           "--host", host]
    return cmd + (["--window-s", f"{window_s:g}"] if window_s is not None else [])


def start_scope(run_dir: Path, port: int = 0, host: str = "127.0.0.1",
                window_s: float | None = None, timeout_s: float = 60.0) -> ScopeProcess:
    """``hil scope run_dir`` in a child process; its URL once it listens (port 0: any free
    port). The child's stderr goes to this process's stderr."""
    proc = subprocess.Popen(scope_command(Path(run_dir), port, host, window_s),
                            stdout=subprocess.PIPE, text=True, bufsize=1)
    assert proc.stdout is not None
    first: list[str] = []
    reader = threading.Thread(target=lambda: first.append(proc.stdout.readline()),  # type: ignore[union-attr]
                              daemon=True)
    reader.start()
    reader.join(timeout_s)
    line = first[0].strip() if first else ""
    if not line.startswith(URL_PREFIX):
        ScopeProcess(proc, "").stop()
        raise ScopeStartError(f"hil scope {run_dir} did not start (exit "
                              f"{proc.returncode}): {line or 'no address printed'}")
    return ScopeProcess(proc, line[len(URL_PREFIX):].split()[0])
