"""Start ``hil scope`` beside a run, as its own process, and learn its address.

For ``hil loop --scope`` / ``hil run --scope``: the scope reads the run directory only, so
the run's process carries nothing of it. :func:`start_scope` returns once the server
listens (it prints its address first thing), or raises ScopeStartError with what the scope
said.

The child is tied to this process (``--tied``): it runs in a session of its own, so the
terminal's Ctrl-C goes to the run alone (the run decides: it ends ``interrupted`` and the
scope goes on showing it), and it reads its stdin, a pipe from this process, whose end
(this process gone, however: even SIGKILL) ends the scope. :class:`ScopeBeside` is what the
two commands do with it.
"""

from __future__ import annotations

import contextlib
import signal
import socket
import subprocess
import sys
import threading
from dataclasses import dataclass
from pathlib import Path
from typing import TextIO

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
        """End the scope: its tie closed (a tied one ends by itself), then SIGTERM, then
        SIGKILL after ``timeout_s``."""
        if self.process.stdin is not None:
            with contextlib.suppress(OSError):
                self.process.stdin.close()
            with contextlib.suppress(subprocess.TimeoutExpired):
                self.process.wait(min(timeout_s, 5.0))
        if self.process.poll() is None:
            self.process.terminate()
            try:
                self.process.wait(timeout_s)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()


def scope_command(run_dir: Path, port: int, host: str, window_s: float | None,
                  tied: bool = False) -> list[str]:
    cmd = [sys.executable, "-m", "hil", "scope", str(run_dir), "--port", str(port),
           "--host", host]
    cmd += ["--window-s", f"{window_s:g}"] if window_s is not None else []
    return cmd + (["--tied"] if tied else [])


def start_scope(run_dir: Path, port: int = 0, host: str = "127.0.0.1",
                window_s: float | None = None, timeout_s: float = 60.0,
                tied: bool = False) -> ScopeProcess:
    """``hil scope run_dir`` in a child process; its URL once it listens (port 0: any free
    port). The child's stderr goes to this process's stderr. ``tied``: see the module
    docstring."""
    proc = subprocess.Popen(scope_command(Path(run_dir), port, host, window_s, tied),
                            stdout=subprocess.PIPE, text=True, bufsize=1,
                            stdin=subprocess.PIPE if tied else None, start_new_session=tied)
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


def check_port(host: str, port: int) -> None:
    """Refuse, before anything is made, a port that is out of range or cannot be bound
    now (another scope on it); 0 is any free port."""
    if not 0 <= port <= 65535:
        raise ScopeStartError(f"--scope-port must be in 0..65535, got {port}")
    if port == 0:
        return
    try:
        with socket.socket(socket.AF_INET6 if ":" in host else socket.AF_INET) as sock:
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            sock.bind((host, port))
    except OSError as exc:
        raise ScopeStartError(f"--scope: cannot listen on {host}:{port}: "
                              f"{exc.strerror or exc} (another --scope-port, or 0 for any "
                              "free port)") from None


class ScopeBeside:
    """``hil loop --scope`` / ``hil run --scope``: the scope of the run's directory,
    started once the directory exists and before tick 0 (its address printed then, above
    the live status), kept after the run until Ctrl-C when the console is a terminal, and
    ended with the command otherwise (and on every way out: :meth:`stop`)."""

    def __init__(self, port: int, host: str, stream: TextIO | None = None) -> None:
        check_port(host, port)
        self.port, self.host = port, host
        self.stream = stream if stream is not None else sys.stdout
        self.scope: ScopeProcess | None = None

    def start(self, run_dir: Path) -> None:
        self.scope = start_scope(run_dir, self.port, self.host, tied=True)
        print(f"{URL_PREFIX}{self.scope.url} (hil scope {run_dir})", file=self.stream,
              flush=True)

    def linger(self, keep: bool) -> None:
        """After the run: with ``keep``, serve the finished run until Ctrl-C."""
        if not keep or self.scope is None or self.scope.process.poll() is not None:
            return
        print(f"{URL_PREFIX}the run has ended; still serving it at {self.scope.url}; "
              "Ctrl-C stops", file=self.stream, flush=True)
        # Ctrl-C (or SIGTERM) stops the wait, whatever this process inherited: a parent that
        # ignores SIGINT (a pytest-xdist worker, nohup) leaves it ignored here, and Python
        # then raises no KeyboardInterrupt (the run's own handler is gone with the run)
        def stop(_signum: int, _frame: object) -> None:
            raise KeyboardInterrupt

        old = {sig: signal.signal(sig, stop) for sig in (signal.SIGINT, signal.SIGTERM)}
        try:
            with contextlib.suppress(KeyboardInterrupt):
                self.scope.process.wait()
        finally:
            for sig, handler in old.items():
                signal.signal(sig, handler)

    def stop(self) -> None:
        if self.scope is not None:
            self.scope.stop()
            self.scope = None
