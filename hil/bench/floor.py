"""The machine's floor: what an empty realtime loop reaches here, in the same minute.

The bridge's loop misses a tick when it does too much between deadlines, or when the
machine takes the CPU away (another task, or the hypervisor descheduling the virtual CPU).
To tell the two apart, the benchmark runs this probe right before each realtime run: the
same absolute deadlines (``next += period``), the same busy wait, the same overrun rule and
histogram as ``PlantSide.run_realtime``, but each tick only burns ``work_us`` of CPU (no
plant, no bus, no recording, the collector off). What it misses, no Python loop on this
machine could have met in that minute.
"""

from __future__ import annotations

import gc
import time
from collections.abc import Callable
from typing import Any

from hil.loop import osstat
from hil.loop.timing import Histogram


def spin_floor(duration_s: float, rate_hz: float, work_us: float = 100.0,
               now: Callable[[], float] = time.perf_counter) -> dict[str, Any]:
    period = 1.0 / rate_hz
    n = int(round(duration_s * rate_hz))
    work_s = work_us * 1e-6
    late = Histogram()
    overruns = 0
    gc_was = gc.isenabled()
    gc.collect()
    gc.disable()
    before = osstat.sample()
    try:
        deadline = now()
        for _ in range(n):
            deadline += period
            t = now()
            while t < deadline:
                t = now()
            late.add((t - deadline) * 1e6)
            end = t + work_s
            while t < end:
                t = now()
            if t > deadline + period:
                overruns += 1
    finally:
        if gc_was:
            gc.enable()
    return {"ticks": n, "rate_hz": rate_hz, "work_us": work_us, "overruns": overruns,
            "tick_late_us": late.summary(), "os": osstat.delta(before, osstat.sample())}
