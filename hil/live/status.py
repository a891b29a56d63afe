"""Where the live status goes: a terminal, a log, or nowhere (``--quiet``).

:class:`LiveStatus` takes snapshots (hil.live.snapshot) from a loop's slack:

- on a terminal (stdout is one, or ``HIL_STATUS=tty``), each snapshot is one JSON line
  written without blocking to the viewer process (hil.live.view), which draws it with
  rich; a snapshot the pipe has no room for is dropped and counted, never waited for;
- otherwise one plain line each time the run passes another 10 %, and the last state
  if the run ended between two of them.

The loop side costs a snapshot and one ``os.write`` of a few hundred bytes (atomic below
PIPE_BUF), a few times a second, so rendering never runs in the loop's process nor takes
its GIL; the realtime benchmark measures the same run with and without it.
"""

from __future__ import annotations

import contextlib
import json
import os
import select
import subprocess
import sys
from collections.abc import Callable, Iterator
from typing import Any, TextIO

from hil.live import snapshot
from hil.live.text import fraction, plain_line
from hil.loop.dsp_side import DspSide
from hil.loop.plant_side import PlantSide
from hil.record.metrics import RunMetrics

ENV = "HIL_STATUS"  # "tty": the terminal display even where stdout is not a terminal
MODES = ("tty", "plain")
VIEWER_START_S = 10.0  # at most this long to wait for the viewer to be ready


def choose_mode(stream: TextIO) -> str:
    """``tty`` on a terminal (or with ``HIL_STATUS=tty``), else ``plain``."""
    forced = os.environ.get(ENV, "").strip().lower()
    if forced in MODES:
        return forced
    try:
        return "tty" if stream.isatty() else "plain"
    except (AttributeError, ValueError):  # a closed or odd stream
        return "plain"


class LiveStatus:
    """The live status of one run (see the module docstring).

    Parameters
    ----------
    mode : "tty" or "plain".
    stream : where plain lines go, and the viewer's stdout in tty mode (default: stdout).
    """

    def __init__(self, mode: str, stream: TextIO | None = None) -> None:
        if mode not in MODES:
            raise ValueError(f"mode must be one of {MODES}, got {mode!r}")
        self.mode = mode
        self.stream = stream if stream is not None else sys.stdout
        self.shown = 0  # snapshots taken
        self.dropped = 0  # tty: snapshots the pipe had no room for
        self._decile = 0  # plain: tenths already printed
        self._last: dict[str, Any] | None = None
        self._printed_last = True
        self._viewer: subprocess.Popen[bytes] | None = None
        self._fd: int | None = None
        if mode == "tty":
            self._start_viewer()

    def _start_viewer(self) -> None:
        argv = [sys.executable, "-m", "hil.live.view"]
        if os.environ.get(ENV, "").strip().lower() == "tty":
            argv.append("--force-terminal")
        with contextlib.suppress(AttributeError, ValueError, OSError):
            self.stream.flush()
        try:
            out = self.stream.fileno()
        except (AttributeError, ValueError, OSError):
            out = None
        ready_r, ready_w = os.pipe()
        try:
            self._viewer = subprocess.Popen([*argv, "--ready-fd", str(ready_w)],
                                            stdin=subprocess.PIPE, stdout=out,
                                            pass_fds=(ready_w,))
            os.close(ready_w)
            # before the run, not in it: the viewer's start (importing rich, ~0.5 s of CPU
            # on this machine) must not overlap the loop's first ticks
            select.select([ready_r], [], [], VIEWER_START_S)
        finally:
            os.close(ready_r)
        assert self._viewer.stdin is not None
        self._fd = self._viewer.stdin.fileno()
        os.set_blocking(self._fd, False)

    def show(self, snap: dict[str, Any]) -> None:
        """Take one snapshot: never blocks in tty mode, prints at most once per 10 % in
        plain mode."""
        self.shown += 1
        self._last = snap
        if self.mode == "tty":
            if self._fd is None:
                return
            try:
                os.write(self._fd, json.dumps(snap, separators=(",", ":")).encode() + b"\n")
            except BlockingIOError:
                self.dropped += 1
            except OSError:  # the viewer is gone: the run goes on without a status
                self._fd = None
            return
        decile = int(10 * fraction(snap) + 1e-9)
        if decile > self._decile:
            self._decile = decile
            self._print(snap)
        else:
            self._printed_last = False

    def _print(self, snap: dict[str, Any]) -> None:
        self._printed_last = True
        with contextlib.suppress(OSError, ValueError):
            print(plain_line(snap), file=self.stream, flush=True)

    def close(self) -> None:
        """After the run: the last state (plain), the viewer ended (tty)."""
        if self.mode == "plain":
            if self._last is not None and not self._printed_last:
                self._print(self._last)
            return
        viewer, self._viewer = self._viewer, None
        if viewer is None:
            return
        with contextlib.suppress(OSError):
            assert viewer.stdin is not None
            viewer.stdin.close()
        self._fd = None
        try:
            viewer.wait(timeout=5.0)
        except subprocess.TimeoutExpired:
            viewer.kill()
            viewer.wait(timeout=5.0)


def console_status(quiet: bool) -> LiveStatus | None:
    """The status of a command run from the console: None with ``--quiet``."""
    return None if quiet else LiveStatus(choose_mode(sys.stdout))


@contextlib.contextmanager
def console(quiet: bool) -> Iterator[LiveStatus | None]:
    """:func:`console_status` for the length of a command, closed on every way out."""
    status = console_status(quiet)
    try:
        yield status
    finally:
        if status is not None:
            status.close()


def plant_hook(status: LiveStatus, total_s: float, window_s: tuple[float, float] | None
               ) -> Callable[[PlantSide, RunMetrics], None]:
    """The hook hil.run.bridge.run_plant calls in the loop's slack."""

    def hook(side: PlantSide, metrics: RunMetrics) -> None:
        status.show(snapshot.plant(side, metrics, total_s, window_s))

    return hook


def dsp_hook(status: LiveStatus, total_s: float) -> Callable[[DspSide], None]:
    """The hook the software DSP's serve loop calls between measurements."""

    def hook(side: DspSide) -> None:
        status.show(snapshot.dsp(side, total_s))

    return hook


def sim_hook(status: LiveStatus, dt_s: float, window_s: tuple[float, float] | None
             ) -> Callable[[int, int, RunMetrics], None]:
    """The hook hil.run.sim.run_offline calls every few hundred ms: a bar of ticks."""

    def hook(k: int, n_ticks: int, metrics: RunMetrics) -> None:
        status.show(snapshot.offline(k, n_ticks, dt_s, metrics, window_s))

    return hook
