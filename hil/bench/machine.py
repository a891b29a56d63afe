"""Where and when the figures were taken: machine, versions, git commit, load average."""

from __future__ import annotations

import os
import platform
import subprocess
import time
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[2]


def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def git_commit() -> str:
    try:
        out = subprocess.run(["git", "-C", str(REPO), "rev-parse", "HEAD"], capture_output=True,
                             text=True, timeout=10, check=False)
        dirty = subprocess.run(["git", "-C", str(REPO), "status", "--porcelain", "--",
                                "hil", "plant", "protocol"], capture_output=True, text=True,
                               timeout=10, check=False)
        return out.stdout.strip() + ("+local-changes" if dirty.stdout.strip() else "")
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def load_average() -> list[float] | None:
    try:
        return [round(x, 2) for x in os.getloadavg()]
    except OSError:
        return None


def _version(module: str) -> str:
    try:
        from importlib.metadata import version

        return version(module)
    except Exception:  # noqa: BLE001 - a missing package is "not installed", not an error
        return "not installed"


def machine_info() -> dict[str, Any]:
    u = platform.uname()
    return {
        "date": time.strftime("%Y-%m-%d %H:%M:%S %z"),
        "uname": f"{u.system} {u.release} {u.version} {u.machine}",
        "cpu_model": cpu_model(),
        "cores": os.cpu_count(),
        "python": platform.python_version(),
        "numpy": _version("numpy"),
        "scipy": _version("scipy"),
        "python-can": _version("python-can"),
        "cantools": _version("cantools"),
        "git_commit": git_commit(),
        "load_average_at_start": load_average(),
    }


def rss_kib() -> int | None:
    """Resident set size now (VmRSS from /proc/self/status), KiB."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    except OSError:
        pass
    return None
