"""Pinning a process to one CPU (``--cpu``), with a one-line error for a CPU it may not use.

With the plant and the software DSP in two processes on one machine, the kernel may wake
the DSP on the plant's core and preempt the loop for it; pinning them to different cores
keeps the loop's core its own (BENCHMARKS.md §4 compares udp_multicast runs both ways).
Linux only (``os.sched_setaffinity``).
"""

from __future__ import annotations

import os

from hil.errors import ConfigError


def allowed_cpus() -> set[int] | None:
    """CPUs this process may run on, or None where the OS cannot say."""
    get = getattr(os, "sched_getaffinity", None)
    return set(get(0)) if get else None


def pin(cpu: int, what: str = "--cpu") -> None:
    """Run this process on ``cpu`` only (any CPU the kernel allows, not only the ones of
    the mask inherited from a pinned parent)."""
    setter = getattr(os, "sched_setaffinity", None)
    if setter is None:
        raise ConfigError(f"{what} {cpu}: CPU pinning needs Linux (os.sched_setaffinity)")
    try:
        setter(0, {cpu})
    except (OSError, ValueError, OverflowError):
        raise ConfigError(f"{what} {cpu}: not a CPU this process may use (this machine has "
                          f"CPUs 0-{(os.cpu_count() or 1) - 1})") from None
