"""How a run ended, in one vocabulary for every kind of run: summary.json's ``ended``,
``exit_code`` and ``cause``.

``ended`` is one of :data:`EXIT_CODES`' keys and always matches ``exit_code``:

========== ==== ==============================================================
completed  0    every tick made, no fault
fault      1    a fault: a safe state was entered (watchdog, bad frames, the DSP's
                own fault, a lock-step timeout, the plant FMU failing), no DSP was
                heard, or the run crashed
config     2    a bad configuration found once the run had started
bus        3    the bus failed while running
interrupted 130 SIGINT/SIGTERM
killed     137  the process died (SIGKILL, OOM); written by the recovery of a run
========== ==== ==============================================================

A run that started in the safe state (hil.run.start_safe) and was never re-enabled by the
DSP ends ``fault`` too, cause ``not_reenabled``: its whole length was at zero torque.

``running`` is what a summary says while its run is alive. ``cause`` (None for a clean
run) names what happened first and when, in plant time: ``{"kind", "t_s", "detail"}``,
kind one of :data:`CAUSE_KINDS`. The safe state is how a cause was detected, not the
cause: after ``dsp_kill_at_s=1`` the cause is ``dsp_died`` at 1.0 s, the watchdog's trip
at 1.004 s is in ``loop.safe_states``.
"""

from __future__ import annotations

from typing import Any

EXIT_CODES: dict[str, int] = {"completed": 0, "fault": 1, "config": 2, "bus": 3,
                              "interrupted": 130, "killed": 137}
EXIT_OK, EXIT_FAULT, EXIT_INTERRUPTED = 0, 1, 130
RUNNING = "running"

#: what the supervisor's first fault (hil.loop.safety) says the cause was
FAULT_CAUSE = {
    "watchdog": "dsp_silent",  # no valid command for watchdog_ms
    "lockstep_timeout": "dsp_silent",  # no command answering the tick
    "bad_frames": "bad_frames",
    "dsp_fault": "dsp_fault",  # the DSP reported a fault (its controller failed)
    "bus_error": "bus_error",
    "plant_fmu": "plant_fmu",  # the plant FMU failed (hil.fmi.plant_fmu)
}
#: the cause kinds (their words on the console: hil.record.findings.CAUSE_WORDS)
CAUSE_KINDS = ("dsp_died", "dsp_silent", "dsp_fault", "bad_frames", "bus_error", "no_dsp",
               "crash", "config", "plant_fmu", "not_reenabled")


def exit_code_of(ended: str) -> int:
    """The exit code that goes with ``ended``."""
    return EXIT_CODES[ended]


def cause(kind: str, t_s: float, detail: str) -> dict[str, Any]:
    """A summary's ``cause``."""
    assert kind in CAUSE_KINDS, kind
    return {"kind": kind, "t_s": float(t_s), "detail": detail}


def plant_outcome(stop_reason: str | None, events: list[dict[str, Any]],
                  crash: dict[str, Any] | None) -> tuple[str, dict[str, Any] | None]:
    """(ended, cause) of a plant run, as the plant side saw it.

    ``stop_reason`` is hil.loop.plant_side.PlantSide.stop_reason (None: every tick made),
    ``events`` the recorder's notable events (``safe_state``: t_s, detail "fault: words";
    ``no_dsp``), ``crash`` a cause already made for an exception (:func:`crash_cause`).
    """
    first_safe = next((e for e in events if e["kind"] == "safe_state"), None)
    if crash is not None:
        return {"config": "config", "bus_error": "bus"}.get(crash["kind"], "fault"), crash
    found = None
    if first_safe is not None and not str(first_safe.get("detail", "")).startswith(
            "interrupted"):
        fault, _, words = str(first_safe["detail"]).partition(": ")
        found = cause(FAULT_CAUSE.get(fault, "dsp_fault"), first_safe["t_s"], words or fault)
    if stop_reason == "interrupted":
        return "interrupted", found
    if stop_reason == "no_dsp":
        said = next((e["detail"] for e in events if e["kind"] == "no_dsp"), "no DSP heard")
        return "fault", cause("no_dsp", 0.0, said + " (before tick 0)")
    if stop_reason == "bus_error":
        return "bus", found
    return ("fault" if found else "completed"), found


def crash_cause(exc: BaseException, t_s: float) -> dict[str, Any]:
    """The cause of a run ended by an exception: a configuration or bus error named as
    such, anything else a crash."""
    from hil.errors import BusError, ConfigError

    kind = ("config" if isinstance(exc, ConfigError)
            else "bus_error" if isinstance(exc, BusError) else "crash")
    return cause(kind, t_s, f"{type(exc).__name__}: {exc}")


def plant_fault_cause(exc: BaseException | None) -> dict[str, Any] | None:
    """The cause of an offline run ended by its plant FMU failing (None if it did not)."""
    if exc is None:
        return None
    return cause("plant_fmu", getattr(exc, "t_s", 0.0), str(exc))


def dsp_died(summary: dict[str, Any], t_s: float, detail: str) -> None:
    """The DSP is known dead (its process's exit code, the injected kill) from ``t_s``:
    ``dsp.died_at_s``; and a silence the plant saw from then on was its death (cause
    ``dsp_died``, the watchdog only detected it). A silence or a fault before the death
    stays the cause: it came first."""
    summary.setdefault("dsp", {})["died_at_s"] = t_s
    found = summary.get("cause")
    if summary.get("ended") not in ("fault", "completed", "interrupted"):
        return
    if found is not None and (found["kind"] != "dsp_silent" or found["t_s"] < t_s - 1e-9):
        return
    seen = f"; detected at {found['t_s']:.3f} s: {found['detail']}" if found else ""
    summary["cause"] = cause("dsp_died", t_s, detail + seen)
    if summary["ended"] == "completed":
        summary["ended"] = "fault"
    summary["exit_code"] = exit_code_of(summary["ended"])
