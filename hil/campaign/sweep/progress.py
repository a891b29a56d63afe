"""The progress line of a campaign: cases done, rate and time left.

On a terminal it is one line redrawn in place (``\\r``); elsewhere (a log, CI) a plain
line at most every ``every_s`` seconds. Time comes from an injectable clock, so tests
drive it without waiting.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from typing import TextIO

__all__ = ["Progress", "format_duration"]


def format_duration(seconds: float) -> str:
    """``"1:02:03"``, ``"2:03"``, ``"45 s"``."""
    if seconds != seconds or seconds == float("inf"):
        return "?"
    s = int(round(seconds))
    h, rem = divmod(s, 3600)
    m, sec = divmod(rem, 60)
    if h:
        return f"{h}:{m:02d}:{sec:02d}"
    return f"{m}:{sec:02d}" if m else f"{sec} s"


class Progress:
    """Counts finished cases of ``total`` (``done`` of them finished before this run)."""

    def __init__(self, total: int, done: int = 0, *, stream: TextIO | None = None,
                 tty: bool | None = None, clock: Callable[[], float] = time.monotonic,
                 every_s: float = 10.0, width: int = 24) -> None:
        self.total = total
        self.done = done
        self._start_done = done
        self.stream = stream if stream is not None else sys.stderr
        self.tty = self.stream.isatty() if tty is None else tty
        self.clock = clock
        self.every_s = every_s
        self.width = width
        self._t0 = clock()
        self._last_print = -float("inf")

    @property
    def rate(self) -> float:
        """Cases per second in this run."""
        dt = self.clock() - self._t0
        return (self.done - self._start_done) / dt if dt > 0 else 0.0

    def line(self) -> str:
        rate = self.rate
        left = (self.total - self.done) / rate if rate > 0 else float("inf")
        frac = self.done / self.total if self.total else 1.0
        bar = "#" * int(round(frac * self.width))
        return (f"sweep [{bar:<{self.width}}] {self.done}/{self.total} cases, "
                f"{rate:.3g} cases/s, {format_duration(left)} left")

    def update(self, n: int) -> None:
        self.done += n
        now = self.clock()
        if self.tty:
            self.stream.write("\r" + self.line() + "\x1b[K")
            self.stream.flush()
        elif now - self._last_print >= self.every_s or self.done >= self.total:
            self._last_print = now
            self.stream.write(self.line() + "\n")
            self.stream.flush()

    def finish(self) -> None:
        if self.tty:
            self.stream.write("\n")
            self.stream.flush()
