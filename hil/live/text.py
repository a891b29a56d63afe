"""The live status in words: the same lines on a terminal (under a progress bar) and in a
log (one plain line per 10 %), from a snapshot of hil.live.snapshot."""

from __future__ import annotations

from typing import Any

from hil.record.findings import CAUSE_WORDS

# the supervisor's fault names in the words of the end summary (hil.record.findings)
FAULT_WORDS = {**CAUSE_WORDS, "watchdog": "watchdog: DSP silent",
               "lockstep_timeout": "lock-step timeout", "interrupted": "interrupted",
               "start_safe": "started safe, waiting for the DSP's re-enable"}


def fraction(snap: dict[str, Any]) -> float:
    """How far the run is, 0..1 (of plant time; of ticks for hil sim)."""
    if snap.get("ticks_total"):
        return min(1.0, snap["ticks"] / snap["ticks_total"])
    total = snap.get("total_s") or 0.0
    return min(1.0, snap.get("t_s", 0.0) / total) if total > 0 else 0.0


def _mrad(v: float | None) -> str:
    return "n/a" if v is None else f"{v:.4g} mrad"


def progress_text(snap: dict[str, Any]) -> str:
    """``3.2 of 10 s, 3200 ticks`` (``3200 of 10000 ticks`` for hil sim)."""
    if snap.get("ticks_total"):
        return f"{snap['ticks']} of {snap['ticks_total']} ticks"
    return f"{snap.get('t_s', 0.0):.1f} of {snap.get('total_s', 0.0):g} s, {snap['ticks']} ticks"


def safe_text(snap: dict[str, Any]) -> str:
    """The safe state in words: which trip, since when, zero torque."""
    if snap.get("kind") == "dsp":
        state = snap.get("plant_state")
        return ("plant: SAFE STOP (zero torque)" if state == "SAFE_STOP"
                else f"plant: {(state or 'not heard').lower()}")
    if not snap.get("safe"):
        again = snap.get("safe_entries") or 0
        return "torque applied" + (f" (re-enabled after {again} safe state(s))" if again else "")
    fault = snap.get("fault") or next(iter(snap.get("faults") or []), "?")
    since = snap.get("safe_since_s")
    more = [f for f in snap.get("faults") or [] if f != fault]
    return (f"SAFE STATE: {FAULT_WORDS.get(fault, fault)}"
            + (f" (+ {', '.join(more)})" if more else "")
            + (f" since {since:.3f} s" if since is not None else "") + ", zero torque")


def detail_lines(snap: dict[str, Any]) -> list[str]:
    """The lines under the bar."""
    kind = snap.get("kind")
    out: list[str] = []
    if kind == "plant":
        worst = snap.get("worst_late_us")
        out.append(f"overruns {snap['overruns']}, worst lateness "
                   + ("n/a" if worst is None else f"{worst:.0f} us")
                   + f"; commands on time {snap['on_time']}, late {snap['late']}, missing "
                   f"{snap['missing']}; rejected frames {snap['rejected']}")
    elif kind == "dsp":
        out.append(f"answered {snap['answered']}, rejected frames {snap['rejected']}, "
                   f"clipped {snap['clipped']}" + (f"; ERROR {snap['error']}"
                                                   if snap.get("error") else ""))
    if kind in ("plant", "dsp"):
        out.append(safe_text(snap))
    mu = snap.get("mu_theta_mrad")
    if mu is not None:
        w = snap.get("window_s")
        within = f" (Eq. 17 window {w[0]:g}-{w[1]:g} s)" if w else ""
        out.append(f"mu_theta so far{within}: az {_mrad(mu[0])}, el {_mrad(mu[1])}")
    return out


def plain_line(snap: dict[str, Any]) -> str:
    """One line for a log: percent, progress and every detail."""
    head = f"{snap.get('kind', 'run')} {100 * fraction(snap):3.0f} %: {progress_text(snap)}"
    return "; ".join([head, *detail_lines(snap)])
