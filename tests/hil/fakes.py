"""Fake time for the bridge's loops: a bus that advances a FakeClock while it "waits".

Wraps a real python-can virtual bus (frames really are encoded, sent and decoded) but a
``recv(timeout)`` that finds nothing moves the fake clock on by ``timeout`` instead of
blocking, so a realtime loop runs deterministically and as fast as the CPU allows.
"""

from __future__ import annotations

import dataclasses
import itertools
from pathlib import Path
from typing import Any

import can

from hil import bridge, scenarios
from hil.clock import FakeClock
from hil.config import load_preset
from hil.faults import FaultSpec

_channels = itertools.count()
SPIN_STEP_S = 20e-6  # what a busy-wait poll "costs" in fake time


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
        # one attempt per call: BusABC.recv would loop on the wall clock
        msg, _ = self._recv_internal(timeout)
        return msg

    def shutdown(self) -> None:
        super().shutdown()
        self._inner.shutdown()


def virtual_pair() -> tuple[can.BusABC, can.BusABC, str]:
    channel = f"test-{next(_channels)}"
    return (can.Bus(interface="virtual", channel=channel),
            can.Bus(interface="virtual", channel=channel), channel)


def run_fake_loop(
    out: Path,
    *,
    preset: str = "bench",
    scenario: scenarios.ScenarioSpec | None = None,
    controller: str = "smc_rbf",
    mode: str = "realtime",
    faults: FaultSpec | None = None,
    reenable_after_ms: float | None = None,
    duration_s: float = 1.0,
    inject: Any = None,
    preset_changes: dict[str, Any] | None = None,
    wrap_plant_bus: Any = None,
    patch_dsp: Any = None,
) -> tuple[dict[str, Any], Any]:
    """Plant + inline software DSP on a virtual bus, in fake time. Returns (summary, dsp).

    ``inject(k, rogue_bus)`` is called after every tick with a third bus on the same
    channel, to put arbitrary frames on the wire.
    """
    p = load_preset(preset)
    if preset_changes:
        p = dataclasses.replace(p, **preset_changes)
    spec = scenario or scenarios.ScenarioSpec(name="step", duration_s=duration_s)
    sc = scenarios.build(spec, p.dt_s)
    clock = FakeClock(1000.0)
    plant_inner, dsp_bus, channel = virtual_pair()
    rogue = can.Bus(interface="virtual", channel=channel) if inject else None
    faults = faults or FaultSpec()
    dsp = bridge.make_dsp(dsp_bus, p, sc, controller, clock, faults, reenable_after_ms)
    if patch_dsp is not None:
        patch_dsp(dsp)
    plant_bus = FakeTimeBus(plant_inner, clock)
    if wrap_plant_bus is not None:
        plant_bus = wrap_plant_bus(plant_bus)

    def idle() -> None:
        dsp.service(0.0)
        dsp.heartbeat()

    def on_tick(k: int) -> None:
        if inject is not None:
            inject(k, rogue)

    try:
        summary = bridge.run_plant(p, sc, plant_bus, out, mode=mode, clock=clock, faults=faults,
                                   idle=idle, spin_s=0.0002, labels={"controller": controller},
                                   on_tick=on_tick, seed=spec.seed)
    finally:
        plant_bus.shutdown()
        dsp_bus.shutdown()
        if rogue is not None:
            rogue.shutdown()
    return summary, dsp


class DyingBus(can.BusABC):
    """A bus that works until ``fail_after`` sends, then raises like a bus that went away."""

    def __init__(self, inner: can.BusABC, fail_after: int) -> None:
        self._inner = inner
        self._left = fail_after
        super().__init__(channel="dying")

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        if self._left <= 0:
            raise can.CanOperationError("Network is down [Error Code 100]")
        self._left -= 1
        self._inner.send(msg, timeout)

    def _recv_internal(self, timeout: float | None) -> tuple[can.Message | None, bool]:
        if self._left <= 0:
            raise can.CanOperationError("Network is down [Error Code 100]")
        return self._inner.recv(timeout), False

    def recv(self, timeout: float | None = None) -> can.Message | None:
        msg, _ = self._recv_internal(timeout)
        return msg
