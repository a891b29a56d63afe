"""Assertions in the domain's words, for tests of a DSP (examples/dsp_acceptance/).

Each raises ``AssertionError`` naming the figure, the bound and the run directory, so a
failing CI job says what was measured and where the traffic and signals are:

    assert_settles_within(run, 0.5)   # AssertionError: az settling time 0.83 s > 0.5 s ...
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from hil.api.run import Run

AXES = ("az", "el")


def _fail(run: Run, what: str) -> None:
    raise AssertionError(f"{what}; run {run.run_dir}")


def _loop(run: Run) -> dict[str, Any]:
    loop = run.loop
    if not loop:
        _fail(run, "not a bridge run (no loop section in summary.json)")
    return loop


def assert_settles_within(run: Run, max_s: float, axes: Sequence[str] = AXES) -> None:
    """The step settles (within the 2 % band, hil.record.metrics) in at most ``max_s``."""
    for axis in axes:
        t_s = run.metrics[axis]["settling_time_s"]
        if t_s is None:
            _fail(run, f"{axis} never settles within the 2 % band (bound {max_s:g} s; the step "
                       f"must lie inside the run, duration {run.summary['duration_s']:g} s)")
        if t_s > max_s:
            _fail(run, f"{axis} settling time {t_s:.4g} s > bound {max_s:g} s (2 % band)")


def assert_mu_theta_below(run: Run, bound_rad: float, axes: Sequence[str] = AXES) -> None:
    """μθ, the mean absolute pointing error over the scenario's window, below ``bound_rad``."""
    window = run.summary.get("window_s")
    for axis in axes:
        mu = run.metrics[axis]["mean_abs_error_rad"]
        if mu is None or not mu < bound_rad:
            _fail(run, f"{axis} mu_theta {mu * 1e3 if mu is not None else float('nan'):.4g} "
                       f"mrad >= bound {bound_rad * 1e3:.4g} mrad over the window {window} s")


def assert_no_safe_state(run: Run) -> None:
    """The plant never entered its safe state (zero torque) and the run completed."""
    loop = _loop(run)
    entries = loop.get("safe_state_entries", 0)
    if entries or run.ended != "completed":
        first = loop.get("first_fault")
        _fail(run, f"{entries} safe state entr{'y' if entries == 1 else 'ies'} (bound 0), "
                   f"ended {run.ended}, first fault {first}")


def assert_commands_on_time(run: Run, min_fraction: float = 1.0) -> None:
    """At least ``min_fraction`` of the ticks had their command before being stepped."""
    loop = _loop(run)
    frac = loop.get("fraction_on_time")
    if frac is None or frac < min_fraction:
        _fail(run, f"commands on time {loop.get('commands_on_time')} of {loop.get('ticks')} "
                   f"ticks (fraction {frac if frac is not None else float('nan'):.6g} < bound "
                   f"{min_fraction:g}; late {loop.get('commands_late')}, missing "
                   f"{loop.get('commands_missing')})")


def assert_no_rejected_frames(run: Run) -> None:
    """No frame was rejected, by the plant side or (where it reports) the software DSP."""
    plant = {k: v for k, v in _loop(run).get("rejected", {}).items() if v}
    dsp = {k: v for k, v in (run.summary.get("dsp") or {}).get("rejected", {}).items() if v}
    if plant or dsp:
        _fail(run, f"rejected frames: plant {plant or 0}, DSP {dsp or 0} (bound 0)")
