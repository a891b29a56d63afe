"""The realtime run without the scope and with it attached (issue 25's benchmark).

The same run (hil.bench.realtime.run: the step, smc_rbf, 1 kHz, the virtual bus) three ways,
back to back, each after its own floor (hil.bench.floor.spin_floor):

- ``none``: no scope;
- ``scope``: ``hil scope`` on the run's directory, as ``hil loop --scope`` starts it (a
  process of its own, tied to this one), with no page open: what the bench PC pays while
  the engineer's browser is closed or on another machine and idle;
- ``scope+browser``: the same with a headless Chromium (Debian's ``chromium``) showing the
  page on this machine, the worst case: a browser drawing 1 kHz traces on the bench PC
  (docs/scope.md says to browse from the desk instead). Skipped, and said, without
  chromium.

The figures are the run's own summary.json (loop_figures), and beside them the CPU time
the scope (and the browser: its whole process group) took during the run, which resolves
a cost the overruns of a noisy machine cannot; nothing here is a test.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
import time
import urllib.request
from pathlib import Path
from typing import Any

from hil.bench.floor import spin_floor
from hil.bench.realtime import loop_figures, run

WAYS = {"none": "none",
        "scope": "hil scope attached, no page open",
        "scope+browser": "hil scope attached, headless Chromium on this machine showing it"}
BROWSER_NAMES = ("chromium", "chromium-browser")


def _browser(url: str) -> tuple[subprocess.Popen[bytes], Path] | None:
    exe = next((shutil.which(n) for n in BROWSER_NAMES if shutil.which(n)), None)
    if exe is None:
        return None
    profile = Path(tempfile.mkdtemp(prefix="bench-scope-chromium-"))
    proc = subprocess.Popen([exe, "--headless=new", "--no-sandbox", "--disable-gpu",
                             "--no-first-run", "--disable-dev-shm-usage",
                             f"--user-data-dir={profile}", "--window-size=1400,1700", url],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)  # its renderers share its group: counted
    return proc, profile


def _cpu_s(pgid: int) -> float:
    """User + system CPU seconds of the processes of group ``pgid`` (Linux /proc)."""
    tick = os.sysconf("SC_CLK_TCK")
    total = 0
    for d in os.listdir("/proc"):
        if not d.isdigit():
            continue
        try:
            fields = Path(f"/proc/{d}/stat").read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[2]) == pgid:  # fields after the name: state ppid pgrp ...
            total += int(fields[11]) + int(fields[12])  # utime stime
    return total / tick


def _page_open(url: str, timeout_s: float = 60.0) -> bool:
    """Whether the scope has a page (a browser session) within ``timeout_s``."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        try:
            with urllib.request.urlopen(f"{url}data?last=0", timeout=10) as r:
                if b'"session": null' not in r.read():
                    return True
        except OSError:
            pass
        time.sleep(0.5)
    return False


def scope_pair(out_root: Path, duration_s: float, rate_hz: float = 1000.0,
               bus: str = "virtual", ways: tuple[str, ...] = tuple(WAYS)) -> dict[str, Any]:
    from hil.scope.launch import start_scope

    runs: list[dict[str, Any]] = []
    for way in ways:
        out = out_root / f"realtime-{bus}-{rate_hz:g}hz-scope-{way.replace('+', '-')}"
        browser = None
        scope = None
        if way != "none":
            out.mkdir(parents=True, exist_ok=True)
            scope = start_scope(out, port=0, tied=True)
        try:
            if way == "scope+browser":
                assert scope is not None
                browser = _browser(scope.url)
                if browser is None:
                    runs.append({"scope": WAYS[way], "skipped": "no chromium on PATH"})
                    continue
                if not _page_open(scope.url):
                    runs.append({"scope": WAYS[way], "skipped": "the page did not open"})
                    continue
            before = spin_floor(duration_s, rate_hz)
            groups = {"scope": scope.process.pid if scope else None,
                      "browser": browser[0].pid if browser else None}
            cpu0 = {k: _cpu_s(g) for k, g in groups.items() if g is not None}
            summary = run(out, bus, rate_hz, duration_s)
            cpu = {f"{k}_cpu_s": _cpu_s(groups[k]) - c for k, c in cpu0.items()}
        finally:
            if browser is not None:
                browser[0].terminate()
                browser[0].wait(30)
                shutil.rmtree(browser[1], ignore_errors=True)
            if scope is not None:
                scope.stop()
        runs.append({**loop_figures(summary, out), "floor": before, "scope": WAYS[way], **cpu})
    return {
        "what": f"{bus} bus, {rate_hz:g} Hz, {duration_s:g} s each, unpinned, back to back, "
                "each after its floor: the run without the scope, with `hil scope` attached "
                "to its directory as `hil loop --scope` starts it (no page open), and with a "
                "headless Chromium showing the page on this machine (the worst case: the "
                "browser on the bench PC)",
        "runs": runs,
    }
