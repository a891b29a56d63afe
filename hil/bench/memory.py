"""Memory of long runs and the size of their recordings.

Each run is its own ``python -m hil`` process, and its peak resident memory is that
process's ``ru_maxrss``, as a small launcher process that started it reports it
(:class:`MeasuredChild`): nothing the benchmark itself holds counts. (Forked straight from
the benchmark, a child's ``ru_maxrss`` would start at the benchmark's own size: Linux copies
the parent's memory map at fork and keeps its high-water mark through exec.) Figures:

- ``hil sim`` of the step scenario, a short and a long run (1 min and 60 min in the full
  benchmark): max RSS of each and their ratio (target: long <= 1.2 x short);
- ``hil loop`` realtime on the virtual bus, a short run here; the soak of the reliability
  section is the long one (``hil loop`` for 10 min in its own process, hil.bench.reliability);
- bytes per second of run of each signals format (``--signals signals.csv|.parquet|.mf4``,
  those whose extra is installed) and of traffic.log.
"""

from __future__ import annotations

import importlib.util
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

TARGET_RATIO = 1.2
FORMAT_MODULES = {"signals.csv": None, "signals.parquet": "pyarrow", "signals.mf4": "asammdf"}


# argv[1]: where to write "exit_code max_rss_kib"; argv[2:]: the run. A fresh interpreter
# is ~10 MB, the floor of what its child can report.
_LAUNCHER = ("import os, subprocess, sys\n"
             "p = subprocess.Popen(sys.argv[2:])\n"
             "_, status, usage = os.wait4(p.pid, 0)\n"
             "open(sys.argv[1], 'w').write("
             "f'{os.waitstatus_to_exitcode(status)} {usage.ru_maxrss}')\n")


class MeasuredChild:
    """``argv`` run by a small launcher process (its own session) that reports the run's
    exit code and ``ru_maxrss``; :attr:`pid` is the launcher's, whose only child is the run.
    """

    def __init__(self, argv: list[str], stdout: Any = None, stderr: Any = None,
                 cwd: Path | None = None) -> None:
        fd, self._report = tempfile.mkstemp(prefix="hil-bench-rss-")
        os.close(fd)
        self.proc = subprocess.Popen([sys.executable, "-c", _LAUNCHER, self._report, *argv],
                                     stdout=stdout, stderr=stderr, cwd=cwd,
                                     start_new_session=True)
        self.pid = self.proc.pid

    def kill(self) -> None:
        """The launcher and the run (the whole session)."""
        try:
            os.killpg(self.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass

    def wait(self) -> tuple[int, int]:
        """(exit code, max RSS KiB) of the run; (the launcher's code, 0) if it was killed."""
        code = self.proc.wait()
        try:
            text = Path(self._report).read_text(encoding="utf-8").split()
            return int(text[0]), int(text[1])
        except (OSError, IndexError, ValueError):
            return code, 0
        finally:
            Path(self._report).unlink(missing_ok=True)


def run_child(args: list[str]) -> dict[str, Any]:
    """``python -m hil ARGS`` to its end: exit code, wall time, max RSS in KiB."""
    t0 = time.perf_counter()
    with tempfile.TemporaryFile() as err_file:
        child = MeasuredChild([sys.executable, "-m", "hil", *args],
                              stdout=subprocess.DEVNULL, stderr=err_file)
        code, rss = child.wait()
        err_file.seek(0)
        err = err_file.read().decode(errors="replace")
    return {"args": args, "exit_code": code, "wall_s": time.perf_counter() - t0,
            "max_rss_kib": rss, "stderr": err.strip()[-400:]}


def sim_rss(out_root: Path, short_s: float, long_s: float) -> dict[str, Any]:
    runs = {}
    for name, dur in (("short", short_s), ("long", long_s)):
        runs[name] = {"duration_s": dur, **run_child(
            ["sim", "--duration-s", f"{dur:g}", "--out", str(out_root / f"memory-sim-{name}"),
             "--force"])}
    ratio = runs["long"]["max_rss_kib"] / max(1, runs["short"]["max_rss_kib"])
    return {**runs, "ratio_long_over_short": ratio, "target_ratio": TARGET_RATIO,
            "target_met": ratio <= TARGET_RATIO}


def loop_rss(out_root: Path, duration_s: float) -> dict[str, Any]:
    out = out_root / "memory-loop"
    r = run_child(["loop", "--duration-s", f"{duration_s:g}", "--out", str(out), "--force",
                   "--quiet"])
    traffic = out / "traffic.log"
    return {"duration_s": duration_s, **r,
            "traffic_bytes_per_s": traffic.stat().st_size / duration_s if traffic.exists()
            else None}


def format_sizes(out_root: Path, duration_s: float) -> list[dict[str, Any]]:
    rows = []
    for name, module in FORMAT_MODULES.items():
        if module is not None and importlib.util.find_spec(module) is None:
            rows.append({"signals": name, "skipped": f"{module} not installed"})
            continue
        out = out_root / f"memory-format-{Path(name).suffix[1:]}"
        r = run_child(["sim", "--duration-s", f"{duration_s:g}", "--signals", name, "--out",
                       str(out), "--force"])
        size = (out / name).stat().st_size if (out / name).exists() else None
        rows.append({"signals": name, "duration_s": duration_s, "bytes": size,
                     "bytes_per_s": size / duration_s if size else None,
                     "wall_s": r["wall_s"], "exit_code": r["exit_code"]})
    return rows


def measure(out_root: Path, sim_short_s: float, sim_long_s: float, loop_s: float,
            format_s: float) -> dict[str, Any]:
    return {
        "what": f"max RSS of each run in its own process (ru_maxrss): hil sim step "
                f"{sim_short_s:g} s and {sim_long_s:g} s (target: long <= {TARGET_RATIO:g} x "
                f"short), hil loop realtime on the virtual bus {loop_s:g} s (the soak is the "
                f"long loop run); bytes per second of run of each signals format from "
                f"{format_s:g} s of hil sim at 1 kHz",
        "sim": sim_rss(out_root, sim_short_s, sim_long_s),
        "loop": loop_rss(out_root, loop_s),
        "formats": format_sizes(out_root, format_s),
    }
