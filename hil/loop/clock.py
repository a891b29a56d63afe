"""Clocks: the real monotonic one, and a fake one that tests drive by hand.

Everything timed in the bridge takes a ``Clock`` (``now()`` in seconds, ``sleep(s)``),
the way simple-pid takes its time function: tests pass :class:`FakeClock` and never wait
or assert on wall-clock speed.

Measured on this kind of machine: a sleep overshoots by 0.4-5 ms (p99-max), so a 1 kHz
loop cannot sleep at all and meet its deadlines; busy-waiting the last part of each period
gives ~3 us p99. :func:`wait_until` therefore only sleeps while more than ``spin_s`` is
left and spins (polling) for the rest.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Protocol


class Clock(Protocol):
    def now(self) -> float:
        """Monotonic time in seconds."""
        ...

    def sleep(self, duration_s: float) -> None:
        """Block for ``duration_s`` seconds (may overshoot)."""
        ...


class MonotonicClock:
    """``time.perf_counter`` (monotonic, highest resolution) and ``time.sleep``."""

    def now(self) -> float:
        return time.perf_counter()

    def sleep(self, duration_s: float) -> None:
        if duration_s > 0:
            time.sleep(duration_s)


class FakeClock:
    """Time that moves only when told to: ``sleep`` and ``advance`` add to it."""

    def __init__(self, start_s: float = 0.0) -> None:
        self.t_s = start_s

    def now(self) -> float:
        return self.t_s

    def sleep(self, duration_s: float) -> None:
        if duration_s > 0:
            self.t_s += duration_s

    def advance(self, duration_s: float) -> None:
        self.t_s += duration_s


def wait_until(
    clock: Clock,
    deadline_s: float,
    poll: Callable[[float], None],
    spin_s: float,
    stop: Callable[[], bool] | None = None,
) -> None:
    """Return at ``deadline_s``, calling ``poll(timeout_s)`` meanwhile.

    While more than ``spin_s`` remains, ``poll`` may block up to ``remaining - spin_s``
    (a blocking bus receive is the sleep, so a frame is taken the moment it arrives);
    in the last ``spin_s`` it is called with timeout 0 in a busy loop. Returns early once
    ``stop()`` is true (a fatal error seen while polling).
    """
    while stop is None or not stop():
        remaining = deadline_s - clock.now()
        if remaining <= 0.0:
            return
        if remaining > spin_s:
            poll(remaining - spin_s)
        else:
            poll(0.0)
