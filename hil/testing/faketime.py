"""The bridge in fake time: plant + inline software DSP on a virtual bus, a FakeClock.

Frames really are encoded, sent over python-can's virtual bus, received and decoded; only
time is fake: a ``recv(timeout)`` that finds nothing advances the :class:`FakeClock` by
``timeout`` instead of blocking. A realtime run is then deterministic and as fast as the
CPU allows. The tests and the reliability campaign of ``hil bench`` run on it.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable
from pathlib import Path
from typing import Any

import can

from hil.bus.wrapper import BusWrapper
from hil.config.faults import FaultSpec
from hil.config.preset import Preset
from hil.config.scenarios import Scenario
from hil.loop.clock import FakeClock
from hil.run import bridge

SPIN_STEP_S = 20e-6  # what one busy-wait poll "costs" in fake time
_channels = itertools.count()


class FakeTimeBus(BusWrapper):
    """``inner`` with waiting replaced by advancing ``clock``."""

    single_attempt = True  # BusABC.recv loops on wall time

    def __init__(self, inner: can.BusABC, clock: FakeClock) -> None:
        super().__init__(inner, "fake-time")
        self._clock = clock

    def _recv_internal(self, timeout: float | None) -> tuple[can.Message | None, bool]:
        msg = self._inner.recv(0.0)
        if msg is None:
            self._clock.advance(timeout if timeout else SPIN_STEP_S)
        return msg, False


def run_fake(
    preset: Preset,
    scenario: Scenario,
    out_dir: Path,
    *,
    controller: str = "smc_rbf",
    mode: str = "realtime",
    faults: FaultSpec | None = None,
    reenable_after_ms: float | None = None,
    seed: int = 0,
    inject: Callable[[int, can.BusABC], None] | None = None,
    wrap_plant_bus: Callable[[can.BusABC], can.BusABC] | None = None,
    patch_dsp: Callable[[Any], None] | None = None,
    labels: dict[str, Any] | None = None,
    plant_fmu: Any = None,
    status_line: Callable[..., None] | None = None,
) -> tuple[dict[str, Any], Any]:
    """One run in fake time. Returns (summary, the software DSP).

    ``plant_fmu`` (hil.fmi.plant_fmu.FmuSource) runs an FMU as the plant.
    ``inject(k, rogue_bus)`` is called after every tick with a third bus on the same
    channel, to put arbitrary frames on the wire; ``wrap_plant_bus`` wraps the plant's bus
    (a bus that dies, say); ``patch_dsp`` may alter the DSP before the run;
    ``status_line(side, metrics)`` is the live status hook (hil.run.bridge.run_plant).
    """
    clock = FakeClock(1000.0)
    channel = f"fake-time-{next(_channels)}"
    plant_inner = can.Bus(interface="virtual", channel=channel)
    dsp_bus = can.Bus(interface="virtual", channel=channel)
    rogue = can.Bus(interface="virtual", channel=channel) if inject else None
    faults = faults or FaultSpec()
    plant_bus: can.BusABC = FakeTimeBus(plant_inner, clock)
    if wrap_plant_bus is not None:
        plant_bus = wrap_plant_bus(plant_bus)

    def on_tick(k: int) -> None:
        if inject is not None and rogue is not None:
            inject(k, rogue)

    try:
        summary, dsp = bridge.run_with_inline_dsp(
            preset, scenario, plant_bus, dsp_bus, controller, out_dir, clock=clock,
            faults=faults, reenable_after_ms=reenable_after_ms, patch_dsp=patch_dsp,
            mode=mode, spin_s=0.0002, seed=seed, on_tick=on_tick, plant_fmu=plant_fmu,
            status_line=status_line,
            labels={"controller": controller, "time": "fake", **(labels or {})},
        )
    finally:
        plant_bus.shutdown()
        dsp_bus.shutdown()
        if rogue is not None:
            rogue.shutdown()
    return summary, dsp
