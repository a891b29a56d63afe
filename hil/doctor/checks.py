"""The verdict of one check, and the readers of the /proc and /sys files the checks use."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

OK, WARN, FAIL = "ok", "warn", "fail"
VERDICTS = (OK, WARN, FAIL)


@dataclass(frozen=True)
class Check:
    """One line of ``hil doctor``: a verdict, what was found, what to do about it.

    ``name`` is stable (tests and scripts key on it), ``found`` and ``hint`` are one line
    each, ``data`` holds the figures read (the ``--json`` output).
    """

    name: str
    verdict: str
    found: str
    hint: str = ""
    data: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.verdict not in VERDICTS:
            raise ValueError(f"verdict must be one of {VERDICTS}, got {self.verdict!r}")

    def as_dict(self) -> dict[str, Any]:
        return {"name": self.name, "verdict": self.verdict, "found": self.found,
                "hint": self.hint, "data": self.data}


def read(root: Path, rel: str | Path) -> str | None:
    """The text of ``root/rel`` stripped, or None where it is missing or unreadable."""
    try:
        return (root / rel).read_text(encoding="utf-8", errors="replace").strip()
    except OSError:
        return None


def meminfo(root: Path) -> dict[str, int]:
    """/proc/meminfo as {"SwapTotal": KiB, ...}."""
    out = {}
    for line in (read(root, "proc/meminfo") or "").splitlines():
        name, _, value = line.partition(":")
        if value.split() and value.split()[0].isdigit():
            out[name.strip()] = int(value.split()[0])
    return out


def cpu_dirs(root: Path) -> list[tuple[int, Path]]:
    """(cpu number, its /sys directory), in order."""
    base = root / "sys" / "devices" / "system" / "cpu"
    found = []
    try:
        for d in base.iterdir():
            if d.name.startswith("cpu") and d.name[3:].isdigit():
                found.append((int(d.name[3:]), d))
    except OSError:
        return []
    return sorted(found)


def parse_cpu_list(text: str | None) -> set[int]:
    """``"0-2,5"`` (the kernel's CPU-list format) -> {0, 1, 2, 5}; flags such as isolcpus'
    ``managed_irq,domain,`` and anything else not a number are ignored."""
    cpus: set[int] = set()
    for part in (text or "").split(","):
        lo, _, hi = part.strip().partition("-")
        if lo.isdigit() and (not hi or hi.isdigit()):
            cpus.update(range(int(lo), int(hi or lo) + 1))
    return cpus


def cpu_list(cpus: set[int] | list[int]) -> str:
    """{0, 1, 2, 5} -> ``"0-2,5"``."""
    runs: list[list[int]] = []
    for c in sorted(cpus):
        if runs and c == runs[-1][-1] + 1:
            runs[-1].append(c)
        else:
            runs.append([c])
    return ",".join(f"{r[0]}-{r[-1]}" if len(r) > 1 else str(r[0]) for r in runs)


def cpus_label(cpus: set[int] | list[int]) -> str:
    """"CPU 3" or "CPUs 0-3"."""
    return f"CPU{'s' if len(cpus) > 1 else ''} {cpu_list(cpus)}"


def cmdline_params(root: Path) -> dict[str, str]:
    """The kernel command line as {name: value} (a bare flag maps to "")."""
    params = {}
    for token in (read(root, "proc/cmdline") or "").split():
        if token == "--":
            break  # what follows goes to init, not to the kernel
        name, _, value = token.partition("=")
        params[name] = value
    return params


def limits(root: Path) -> dict[str, str]:
    """/proc/self/limits as {"Max locked memory": soft limit text, ...}."""
    out = {}
    for line in (read(root, "proc/self/limits") or "").splitlines()[1:]:
        parts = line.split()
        # "Max locked memory         8388608   8388608   bytes": the name is the words
        # before the first number or "unlimited"
        for i, word in enumerate(parts):
            if word.isdigit() or word == "unlimited":
                out[" ".join(parts[:i])] = word
                break
    return out
