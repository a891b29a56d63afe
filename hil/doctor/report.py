"""All of ``hil doctor``'s checks, the empty-loop floor beside them, the screen and the JSON."""

from __future__ import annotations

import textwrap
from collections.abc import Callable
from pathlib import Path
from typing import Any

from hil.bench.floor import spin_floor
from hil.bench.realtime import TARGETS
from hil.config.bus_profile import BusProfile
from hil.doctor import can, machine
from hil.doctor.checks import FAIL, OK, VERDICTS, WARN, Check
from hil.loop import rt

# (duration_s, rate_hz, cpu or None) -> hil.bench.floor.spin_floor's dict
Floor = Callable[[float, float, int | None], dict[str, Any]]
WIDTH = 100


def pinned_floor(duration_s: float, rate_hz: float, cpu: int | None) -> dict[str, Any]:
    """``hil bench``'s floor (an empty loop on the same deadlines) on ``cpu``, then the
    process's affinity as it was."""
    pinned = rt.apply(cpu=cpu)
    try:
        return spin_floor(duration_s, rate_hz)
    finally:
        pinned.restore()


def floor_check(duration_s: float, rate_hz: float, cpu: int | None,
                floor: Floor = pinned_floor) -> Check:
    """The empty loop's overruns and lateness: what the machine alone costs the loop."""
    if duration_s <= 0:
        return Check("floor", OK, "not measured (--floor-s 0)")
    r = floor(duration_s, rate_hz, cpu)
    late, os_ = r.get("tick_late_us") or {}, r.get("os") or {}
    p999, worst, target = late.get("p99.9"), late.get("max"), TARGETS["jitter_p99.9_us"]
    steal = os_.get("steal_ms_all_cpus")
    found = (f"{'CPU ' + str(cpu) if cpu is not None else 'not pinned'}, {duration_s:g} s at "
             f"{rate_hz:g} Hz: {r['overruns']} overruns, lateness p99.9 {p999:.0f} µs, max "
             f"{worst:.0f} µs" + (f", steal {steal:.0f} ms" if steal is not None else ""))
    data = {"cpu": cpu, **r}
    if r["overruns"] == 0 and p999 is not None and p999 <= target:
        return Check("floor", OK, found, data=data)
    return Check("floor", WARN, found,
                 f"an empty loop misses here (target p99.9 <= {target:g} µs, no overrun), so "
                 "every run will: the warnings above say what to change; steal is the "
                 "hypervisor's, nothing inside a VM removes it", data)


def diagnose(root: Path, profile: BusProfile, *, cpu: int | None = None, floor_s: float = 5.0,
             rate_hz: float = 1000.0, ip: can.IpRunner = can.run_ip,
             floor: Floor = pinned_floor) -> list[Check]:
    """Every check, in screen order. The floor runs on ``cpu``, or where none is given on
    the last isolated CPU (not pinned where none is isolated)."""
    checks = machine.all_checks(root, cpu)
    if cpu is None:
        isolated = next(c for c in checks if c.name == "isolcpus").data["isolated"]
        cpu = max(isolated) if isolated else None
    checks += can.bus_checks(profile, ip)
    checks.append(floor_check(floor_s, rate_hz, cpu, floor))
    return checks


def counts(checks: list[Check]) -> dict[str, int]:
    return {v: sum(c.verdict == v for c in checks) for v in VERDICTS}


def exit_code(checks: list[Check]) -> int:
    """0 when nothing fails (warnings included), 1 otherwise."""
    return 1 if any(c.verdict == FAIL for c in checks) else 0


def as_json(checks: list[Check], profile: BusProfile, root: Path) -> dict[str, Any]:
    return {"root": str(root), "bus": profile.describe(), "checks": [c.as_dict() for c in checks],
            "counts": counts(checks), "exit_code": exit_code(checks)}


def render(checks: list[Check], profile: BusProfile) -> str:
    """One screen: a line per check (verdict, name, what was found), what to do under the
    ones that warn or fail."""
    lines = [f"hil doctor: this machine and bus {profile.describe()}"]
    pad = " " * 24  # under the found column
    for c in checks:
        lines.append(textwrap.fill(f"  {c.verdict:<5} {c.name:<15} {c.found}", WIDTH,
                                   subsequent_indent=pad))
        if c.hint and c.verdict in (WARN, FAIL):
            lines.append(textwrap.fill(f"-> {c.hint}", WIDTH, initial_indent=pad,
                                       subsequent_indent=pad + "   "))
    n = counts(checks)
    lines.append(f"{n[OK]} ok, {n[WARN]} warn, {n[FAIL]} fail")
    return "\n".join(lines)
