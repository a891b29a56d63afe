"""A plant run that starts in the safe state, left only by the DSP's re-enable handshake.

Between two runs on one bench the DSP stays up; a run that ended in a safe state (the
watchdog, a CRC burst, a signal) leaves a DSP that expects to bring the plant back through
the handshake (docs/dsp-kit.md: REENABLE_REQUEST, then ENABLE). A fresh plant side that
started RUNNING would apply the DSP's torque at once instead. So the next run starts in
SAFE_STOP (hil.loop.safety.Supervisor.start_safe): zero torque until the DSP re-enables.

- :class:`StartSafe`: why a run starts safe ("carried" from a previous run by
  hil.api.Bench, or "asked": ``hil run --start-safe``, ``start_safe=True``);
- :func:`carried_from`: what a finished run hands the next (None if it ended running);
- :func:`section`: summary.json's ``loop.start_safe``;
- :func:`not_reenabled`: the cause of a run that never left it (ended ``fault``, exit 1:
  a run whose whole length was at zero torque did not test what it was asked to).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hil.loop.safety import START_SAFE, Supervisor
from hil.run.outcome import cause

REASONS = ("carried", "asked")


@dataclass(frozen=True)
class StartSafe:
    """Why a run starts in the safe state.

    reason : "carried" (the previous run of the Bench ended safe) or "asked".
    from_run : the run directory it was carried from (None: asked).
    faults : that run's faults active at its end (the safe state it ended in).
    """

    reason: str
    from_run: Path | None = None
    faults: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        assert self.reason in REASONS, self.reason

    def detail(self) -> str:
        """The words of the ``start_safe`` event (events.jsonl)."""
        if self.reason == "carried":
            why = (f"carried from run {self.from_run}, which ended in it "
                   f"(faults: {', '.join(self.faults) or 'none'})")
        else:
            why = "asked (--start-safe)"
        return (f"the run starts in the safe state, {why}: zero torque until the DSP "
                "re-enables (REENABLE_REQUEST, then ENABLE)")

    def as_dict(self) -> dict[str, Any]:
        """Without a path (summary.json names none): the run directory's name only."""
        return {"reason": self.reason,
                "from_run": None if self.from_run is None else self.from_run.name,
                "faults": list(self.faults)}


def carried_from(summary: dict[str, Any], run_dir: Path) -> StartSafe | None:
    """What a finished plant run hands the next run: its safe state, if it ended in one
    (``loop.safe_at_end``), else None. A run that never left a safe state it started in
    hands on the faults that state was carried with."""
    loop = summary.get("loop") or {}
    if not loop.get("safe_at_end"):
        return None
    active = tuple(loop.get("faults_active_at_end") or ())
    faults = tuple(f for f in active if f != START_SAFE)
    if START_SAFE in active:
        faults = tuple((loop.get("start_safe") or {}).get("faults") or ()) + faults
    return StartSafe("carried", run_dir, tuple(dict.fromkeys(faults)))


def section(start: StartSafe | None, sup: Supervisor, dt_s: float,
            ticks: int) -> dict[str, Any] | None:
    """summary.json's ``loop.start_safe`` (None: the run started running): why, when the
    DSP's re-enable left the starting safe state (plant time; None: never) and how many
    ticks were held at zero torque from tick 0 (``ticks_held_safe``)."""
    if start is None:
        return None
    left_s = sup.start_left_s
    held = ticks if left_s is None else min(ticks, int(round(left_s / dt_s)))
    return {**start.as_dict(), "reenabled_at_s": left_s, "ticks_held_safe": held}


def not_reenabled(loop: dict[str, Any]) -> dict[str, Any] | None:
    """The cause of a run that started safe and was never re-enabled, from its ``loop``
    section (None otherwise, or for a run that made no tick)."""
    start = loop.get("start_safe")
    if not start or start["reenabled_at_s"] is not None or not start["ticks_held_safe"]:
        return None
    seen = [f for f in loop.get("faults_active_at_end") or () if f != START_SAFE]
    return cause("not_reenabled", 0.0,
                 f"the run started in the safe state ({start['reason']}) and the DSP never "
                 f"re-enabled it (REENABLE_REQUEST, then ENABLE): {start['ticks_held_safe']} "
                 "ticks at zero torque" + (f"; faults while held: {', '.join(seen)}"
                                            if seen else ""))
