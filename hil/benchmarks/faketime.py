"""Plant + inline software DSP on a virtual bus in fake time (the campaign's time base).

The same construction as tests/hil/fakes.py (which hil/ may not import): a wrapper whose
``recv(timeout)`` that finds nothing advances a :class:`hil.clock.FakeClock` by ``timeout``
instead of blocking. Frames really are encoded, sent, received and decoded; only time is
fake, so a 10 s fault run takes as long as the CPU needs and is reproducible.

Bus faults are injected *inside* the fake-time wrapper (FakeTimeBus(FaultyBus(virtual)))
rather than by ``run_plant`` (which would wrap FaultyBus around it): FaultyBus inherits
``can.BusABC.recv``, which retries until a *wall-clock* timeout, and each retry would move
the fake clock on again (a 10 ms wait became ~200 ms of fake time, tripping the watchdog
at tick 0). The DSP's stall/death faults still go to the DSP as in ``hil loop``.
"""

from __future__ import annotations

import dataclasses
import itertools
from collections.abc import Callable
from pathlib import Path
from typing import Any

import can

from hil import bridge
from hil.clock import FakeClock
from hil.faults import FaultSpec, FaultyBus

SPIN_STEP_S = 20e-6  # what one busy-wait poll "costs" in fake time
_channels = itertools.count()


class FakeTimeBus(can.BusABC):
    def __init__(self, inner: can.BusABC, clock: FakeClock) -> None:
        self._inner = inner
        self._clock = clock
        super().__init__(channel="fake-time")

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        self._inner.send(msg, timeout)

    def _recv_internal(self, timeout: float | None) -> tuple[can.Message | None, bool]:
        msg = self._inner.recv(0.0)
        if msg is None:
            self._clock.advance(timeout if timeout else SPIN_STEP_S)
        return msg, False

    def recv(self, timeout: float | None = None) -> can.Message | None:
        msg, _ = self._recv_internal(timeout)  # one attempt: BusABC.recv loops on wall time
        return msg

    def shutdown(self) -> None:
        super().shutdown()
        self._inner.shutdown()


def run_fake(preset: Any, scenario: Any, out_dir: Path, *, faults: FaultSpec | None = None,
             inject: Callable[[int, can.BusABC], None] | None = None,
             controller: str = "smc_rbf") -> tuple[dict[str, Any], Any]:
    """One realtime run in fake time; ``inject(k, rogue_bus)`` after every tick."""
    clock = FakeClock(1000.0)
    channel = f"bench-fake-{next(_channels)}"
    plant_inner: can.BusABC = can.Bus(interface="virtual", channel=channel)
    dsp_bus = can.Bus(interface="virtual", channel=channel)
    rogue = can.Bus(interface="virtual", channel=channel) if inject else None
    faults = faults or FaultSpec()
    dsp = bridge.make_dsp(dsp_bus, preset, scenario, controller, clock, faults, None)
    tick = [0]
    faulty = None
    if faults.on_bus:
        faulty = plant_inner = FaultyBus(plant_inner, faults, tick=lambda: tick[0])
    plant_faults = dataclasses.replace(faults, drop=0.0, delay=0.0, duplicate=0.0, corrupt=0.0)
    plant_bus = FakeTimeBus(plant_inner, clock)

    def idle() -> None:
        dsp.service(0.0)
        dsp.heartbeat()

    def on_tick(k: int) -> None:
        tick[0] = k
        if inject is not None and rogue is not None:
            inject(k, rogue)

    try:
        summary = bridge.run_plant(preset, scenario, plant_bus, out_dir, mode="realtime",
                                   clock=clock, faults=plant_faults, idle=idle, spin_s=0.0002,
                                   labels={"controller": controller, "time": "fake"},
                                   on_tick=on_tick)
        if faulty is not None:
            summary["loop"]["injected"] = dict(faulty.injected)
            summary["faults"] = faults.as_dict()
    finally:
        plant_bus.shutdown()
        dsp_bus.shutdown()
        if rogue is not None:
            rogue.shutdown()
    return summary, dsp
