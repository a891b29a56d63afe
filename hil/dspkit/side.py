"""The C DSP on a python-can bus: :class:`CDspSide`, DspSide's interface over the kit.

hil/run/bridge.py wires it exactly like :class:`hil.loop.dsp_side.DspSide` (``service``,
``heartbeat``, ``answered``, ``rejected``, ``clipped``, ``error``, ``dead``): on buses
python-can serves in-process (``virtual``) the compiled kit answers in the plant loop's own
thread through the cffi bindings (hil.dspkit.native), every frame through the same C as
``stabilizer-dsp`` and the DSP.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable
from pathlib import Path
from typing import Any

import can

import protocol
from hil.config.faults import FaultSpec
from hil.config.files import config_dir
from hil.config.preset import Preset
from hil.controllers import registry
from hil.loop.clock import Clock
from hil.loop.dsp_side import DspSide

from . import native
from .build import ensure_built
from .presets_c import (
    NEVER,
    NominalFactory,
    check_controller,
    reenable_after_ticks,
    status_every_ticks,
    tick_reference,
    ticks_at,
)


def kit_presets(preset: Preset) -> list[Preset] | None:
    """None (the built-in kit) for a preset of configs/presets/, else a kit of its own."""
    builtin = config_dir() / "presets" / f"{preset.path.stem}.yaml"
    if preset.path.resolve() == builtin.resolve() and preset.name == preset.path.stem:
        return None
    return [preset]


def fault_ticks(faults: FaultSpec, dt_s: float) -> tuple[int, tuple[int, int]]:
    """(kill tick, [stall from, until)) of the software DSP's fault injection, in ticks."""
    kill = NEVER if faults.dsp_kill_at_s is None else ticks_at(faults.dsp_kill_at_s, dt_s)
    stall = (NEVER, NEVER)
    if faults.dsp_stall_at_s is not None:
        stall = (ticks_at(faults.dsp_stall_at_s, dt_s),
                 ticks_at(faults.dsp_stall_at_s + faults.dsp_stall_for_s, dt_s))
    return kill, stall


def make_host(preset: Preset, reference: object, controller_name: str, nominal: NominalFactory,
              *, faults: FaultSpec | None = None, reenable_after_ms: float | None = None
              ) -> tuple[native.Host, Path]:
    """A C DSP node for this run (the kit's double build, as hil sim's and stabilizer-dsp's),
    and the stabilizer-dsp program of the same build."""
    check_controller(controller_name, preset)
    c_port = registry.c_port(controller_name)  # the kit's name of the law
    built = ensure_built(nominal, kit_presets(preset))
    dt_s = preset.dt_s
    kill, stall = fault_ticks(faults or FaultSpec(), dt_s)
    host = native.Host(  # the host build (double), as stabilizer-dsp
        native.load(built.lib_double), preset.name, c_port, dt_s=dt_s,
        status_every_ticks=status_every_ticks(preset.bridge.status_period_ms, dt_s),
        reference=tick_reference(reference, dt_s),
        reenable_after_ticks=reenable_after_ticks(reenable_after_ms, dt_s),
        kill_at_tick=kill, stall_ticks=stall,
    )
    return host, built.exe


class CDspSide:
    """The C kit as the software DSP on a python-can bus (DspSide's interface).

    Parameters are those of :func:`make_host` plus the bus, the clock (the wall-clock
    heartbeat) and ``on_kill`` (called once when the fault injection kills the DSP).
    """

    def __init__(self, bus: can.BusABC, preset: Preset, reference: object, controller_name: str,
                 clock: Clock, nominal: NominalFactory, *, faults: FaultSpec | None = None,
                 reenable_after_ms: float | None = None,
                 on_kill: Callable[[], None] | None = None) -> None:
        self.bus = bus
        self.clock = clock
        self.on_kill = on_kill
        self.host, _exe = make_host(preset, reference, controller_name, nominal,
                                    faults=faults, reenable_after_ms=reenable_after_ms)
        self.dead = False
        self.error: str | None = None

    @property
    def answered(self) -> int:
        return self.host.stat("answered")

    @property
    def clipped(self) -> int:
        return self.host.stat("clipped")

    @property
    def rejected(self) -> Counter:
        return self.host.rejected()

    @property
    def plant_finished(self) -> bool:
        return bool(self.host.stat("plant_finished"))

    # the same drain of the bus as the Python DSP: every frame waiting, blocking up to
    # timeout_s for the first (uses bus, dead and _on_msg)
    service = DspSide.service

    def _on_msg(self, msg: can.Message) -> None:
        flags = ((native.FLAG_EXTENDED if msg.is_extended_id else 0)
                 | (native.FLAG_REMOTE if msg.is_remote_frame else 0)
                 | (native.FLAG_ERROR if msg.is_error_frame else 0)
                 | (native.FLAG_FD if msg.is_fd else 0))
        data = bytes(msg.data)
        dlc = msg.dlc if len(data) == msg.dlc else 0xFF  # DspSide: both must match the DBC
        result, tx = self.host.rx(msg.arbitration_id, flags, dlc, data)
        if result == native.HOST_KILLED:
            self.dead = True
            if self.on_kill is not None:
                self.on_kill()
            return
        for frame in tx:
            self._send(frame)
        if result == native.RX_PAIR and self.error is None and self.host.stat("state") == int(
                protocol.State.FAULT):
            self.error = (f"controller failed at tick {self.host.stat('last_tick')}: "
                          "non-finite torque (C kit)")

    def _send(self, frame: Any) -> None:
        msg = can.Message(arbitration_id=frame.id, is_extended_id=False,
                          data=bytes(frame.data[: frame.dlc]))
        try:
            self.bus.send(msg)
        except (can.CanError, OSError) as exc:
            self.error = f"send failed: {exc}"

    def heartbeat(self) -> None:
        """Wall-clock heartbeat while no measurements drive the tick-time one."""
        if self.dead:
            return
        frame = self.host.heartbeat(int(self.clock.now() * 1e3))
        if frame is not None:
            self._send(frame)


__all__ = ["CDspSide", "fault_ticks", "kit_presets", "make_host"]
