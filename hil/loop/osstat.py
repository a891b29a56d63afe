"""What the operating system and the hypervisor took from the loop while it ran.

A late tick is either the loop's own doing (too much work between deadlines) or the
machine's: the loop was runnable but another task ran on its core (the kernel counts it
as run delay, ``/proc/self/schedstat``), it was switched out involuntarily
(``nonvoluntary_ctxt_switches``), it touched fresh memory (minor page faults), or the
virtual CPU itself was not running because the
hypervisor gave the physical core to someone else (steal time, ``/proc/stat``). Sampling
these before and after a run says which, at the cost of three small file reads.

All of it is Linux; elsewhere (or where /proc is not readable) each figure is None.
"""

from __future__ import annotations

import os
import threading
from dataclasses import dataclass
from pathlib import Path

_PROC = Path("/proc")


@dataclass(frozen=True)
class OsSample:
    run_delay_ns: int | None  # this thread: time runnable, waiting for a CPU
    involuntary_switches: int | None  # this thread: preempted while it wanted to run
    steal_ticks: int | None  # all CPUs: time the hypervisor ran something else (USER_HZ)
    minor_faults: int | None = None  # this thread: pages touched for the first time


def _read(path: Path) -> str | None:
    try:
        return path.read_text()
    except OSError:
        return None


def _thread_dir() -> Path:
    # the calling thread's own counters (the loop's), not the process leader's
    return _PROC / "self" / "task" / str(threading.get_native_id())


def sample() -> OsSample:
    d = _thread_dir()
    run_delay = None
    text = _read(d / "schedstat")
    if text:
        parts = text.split()
        if len(parts) >= 2 and parts[1].isdigit():
            run_delay = int(parts[1])
    switches = None
    text = _read(d / "status")
    if text:
        for line in text.splitlines():
            if line.startswith("nonvoluntary_ctxt_switches:"):
                switches = int(line.split()[1])
    faults = None
    text = _read(d / "stat")
    if text:
        # after the ")" closing the command name: state is field 3, minflt field 10
        fields = text.rsplit(")", 1)[-1].split()
        if len(fields) > 7 and fields[7].isdigit():
            faults = int(fields[7])
    steal = None
    text = _read(_PROC / "stat")
    if text:
        first = text.split("\n", 1)[0].split()
        if first and first[0] == "cpu" and len(first) > 8:
            steal = int(first[8])
    return OsSample(run_delay, switches, steal, faults)


def delta(before: OsSample, after: OsSample) -> dict[str, float | int | None]:
    """The figures of summary.json's ``loop.os`` section."""
    def diff(a: int | None, b: int | None) -> int | None:
        return None if a is None or b is None else b - a

    run_delay = diff(before.run_delay_ns, after.run_delay_ns)
    steal = diff(before.steal_ticks, after.steal_ticks)
    try:
        hz = os.sysconf("SC_CLK_TCK")
    except (ValueError, OSError, AttributeError):
        hz = 100
    return {
        "run_delay_ms": None if run_delay is None else run_delay / 1e6,
        "involuntary_switches": diff(before.involuntary_switches, after.involuntary_switches),
        "minor_faults": diff(before.minor_faults, after.minor_faults),
        # machine-wide, every core, in the kernel's 1/USER_HZ resolution (10 ms here)
        "steal_ms_all_cpus": None if steal is None else steal * 1e3 / hz,
    }
