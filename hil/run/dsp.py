"""The software DSP on its own: built from a preset, served as a process (``hil dsp``)."""

from __future__ import annotations

import os
from collections.abc import Callable

import can

from hil.bus.open import open_bus
from hil.config.bus_profile import BusProfile
from hil.config.faults import FaultSpec
from hil.config.preset import Preset
from hil.config.scenarios import Scenario
from hil.dspkit.side import CDspSide
from hil.errors import BusError
from hil.loop.clock import Clock, MonotonicClock
from hil.loop.dsp_side import DspSide
from hil.run import factory
from hil.run.interrupt import stop_on_signals
from hil.run.outcome import EXIT_CODES, EXIT_FAULT, EXIT_INTERRUPTED, EXIT_OK

#: what hosts the DSP in a run: both speak exactly the DSP's side of the protocol
SoftwareDsp = DspSide | CDspSide


def make_dsp(bus: can.BusABC, preset: Preset, scenario: Scenario, controller_name: str,
             clock: Clock, faults: FaultSpec, reenable_after_ms: float | None,
             on_kill: Callable[[], None] | None = None, impl: str = "python") -> SoftwareDsp:
    """The software DSP on ``bus``: Python (:class:`DspSide`) or, with ``impl`` "c", the DSP
    kit's C through ctypes (:class:`hil.dspkit.side.CDspSide`, the same interface)."""
    if impl == "c":
        return CDspSide(bus, preset, scenario.reference, controller_name, clock,
                        factory.nominal_model, faults=faults,
                        reenable_after_ms=reenable_after_ms, on_kill=on_kill)
    controller = factory.make_controller(preset, scenario, controller_name)
    controller.reset()
    return DspSide(bus, controller, preset.dt_s, clock, faults=faults,
                   status_period_s=preset.bridge.status_period_s,
                   reenable_after_s=None if reenable_after_ms is None else reenable_after_ms / 1e3,
                   max_delta_counter=preset.bridge.max_delta_counter, on_kill=on_kill)


def run_dsp(
    preset: Preset,
    scenario: Scenario,
    profile: BusProfile,
    controller_name: str,
    *,
    faults: FaultSpec | None = None,
    reenable_after_ms: float | None = None,
    idle_timeout_s: float | None = None,
    busy_poll: bool = False,
    status_line: Callable[[DspSide], None] | None = None,
) -> tuple[str, DspSide]:
    """The software DSP as its own process (hil dsp); returns how it ended.
    ``status_line``: the live status, called between measurements (DspSide.serve)."""
    bus = open_bus(profile)
    stop: list[str] = []

    def kill() -> None:
        # a crash, not a shutdown: no goodbye frame, no cleanup
        os._exit(EXIT_CODES["killed"])  # 137, what the plant's run reads as a death

    try:
        dsp = make_dsp(bus, preset, scenario, controller_name, MonotonicClock(),
                       faults or FaultSpec(), reenable_after_ms, on_kill=kill)
        with stop_on_signals(stop.append):
            how = dsp.serve(lambda: bool(stop), idle_timeout_s, busy_poll, status_line)
            if status_line is not None:
                status_line(dsp)  # the last state
    except can.CanError as exc:
        raise BusError(f"bus {profile.describe()} failed: {exc}") from None
    finally:
        bus.shutdown()
    return how, dsp


def dsp_outcome(how: str, dsp: DspSide) -> tuple[str, int]:
    """The one line a software DSP prints when it ends, and its exit code."""
    line = (f"dsp: {how}; answered {dsp.answered} ticks, rejected {dict(dsp.rejected)}, "
            f"clipped {dsp.clipped}" + (f", error: {dsp.error}" if dsp.error else ""))
    if how == "interrupted":
        return line, EXIT_INTERRUPTED
    return line, EXIT_FAULT if dsp.error or how == "idle_timeout" else EXIT_OK
