"""hil.loop.osstat: the machine's share of a run (run delay, involuntary switches, steal)."""

from __future__ import annotations

import mmap
import os
import sys

import pytest

from hil.loop import osstat


def test_delta_converts_units():
    hz = os.sysconf("SC_CLK_TCK") if hasattr(os, "sysconf") else 100
    a = osstat.OsSample(run_delay_ns=1_000_000, involuntary_switches=10, steal_ticks=5,
                        minor_faults=100)
    b = osstat.OsSample(run_delay_ns=4_500_000, involuntary_switches=13, steal_ticks=5 + hz,
                        minor_faults=107)
    d = osstat.delta(a, b)
    assert d == {"run_delay_ms": 3.5, "involuntary_switches": 3, "minor_faults": 7,
                 "steal_ms_all_cpus": 1000.0}


def test_missing_figures_stay_none():
    a = osstat.OsSample(None, None, None, None)
    assert set(osstat.delta(a, a).values()) == {None}


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_sample_reads_this_thread_and_grows_with_work():
    a = osstat.sample()
    assert a.run_delay_ns is not None and a.steal_ticks is not None
    assert a.involuntary_switches is not None and a.minor_faults is not None
    block = mmap.mmap(-1, 64 * 4096)  # fresh anonymous pages: faulted when first written
    for i in range(0, len(block), 4096):
        block[i] = 1
    block.close()
    b = osstat.sample()
    d = osstat.delta(a, b)
    assert d["run_delay_ms"] >= 0 and d["involuntary_switches"] >= 0
    assert d["steal_ms_all_cpus"] >= 0 and d["minor_faults"] >= 1
