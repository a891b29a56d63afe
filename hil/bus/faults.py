"""Fault injection: a bus wrapper that drops, delays, duplicates or corrupts frames.

It wraps any ``can.BusABC`` (python-can's seam: ``send`` and ``_recv_internal``) so the
loop cannot tell it is there. Probabilities are per frame, drawn from one seeded RNG, so a
faulty run is reproducible. Delays are counted in ticks of the plant loop (``tick()``
tells the wrapper where the loop is). The software DSP can also be stalled or killed at a
given plant time (``dsp_stall_at_s``, ``dsp_kill_at_s``); those act in the DSP, not here.

One flag: ``--faults drop=0.01`` ; all of them:
``--faults drop=0.001,delay=0.01,delay_ticks=1-5,duplicate=0.001,corrupt=0.001,seed=7,``
``direction=rx,dsp_stall_at_s=4,dsp_stall_for_s=0.5,dsp_kill_at_s=8``
"""

from __future__ import annotations

import random
from collections.abc import Callable
from typing import Any

import can

from hil.bus.wrapper import BusWrapper
from hil.config.faults import FaultSpec


class FaultyBus(BusWrapper):
    """Wraps ``inner`` and injects the bus faults of ``spec``; counts what it did.

    Receives with one attempt per call: a dropped frame must show as nothing received to
    a loop that waits on its own (possibly fake) clock.
    """

    single_attempt = True

    def __init__(self, inner: can.BusABC, spec: FaultSpec, tick: Callable[[], int]) -> None:
        super().__init__(inner, f"faulty({getattr(inner, 'channel_info', inner)})")
        self._spec = spec
        self._tick = tick
        self._rng = random.Random(spec.seed)
        self._rx_held: list[tuple[int, can.Message]] = []
        self._tx_held: list[tuple[int, can.Message]] = []
        self.injected = {"dropped": 0, "delayed": 0, "duplicated": 0, "corrupted": 0}

    # -- the python-can hooks ------------------------------------------------------------
    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        self._release_tx()
        if self._spec.direction in ("tx", "both"):
            for out, delay in self._mangle(msg):
                if delay:
                    _hold(self._tx_held, self._tick() + delay, out)
                else:
                    self._inner.send(out, timeout)
        else:
            self._inner.send(msg, timeout)

    def _recv_internal(self, timeout: float | None) -> tuple[can.Message | None, bool]:
        self._release_tx()
        due = self._take_due(self._rx_held)
        if due is not None:
            return due, False
        msg = self._inner.recv(timeout)
        if msg is None:
            return None, False
        if self._spec.direction not in ("rx", "both"):
            return msg, False
        first: can.Message | None = None
        for out, delay in self._mangle(msg):
            if delay:
                _hold(self._rx_held, self._tick() + delay, out)
            elif first is None:
                first = out
            else:
                _hold(self._rx_held, self._tick(), out)  # the duplicate, due at once
        return first, False

    # -- internals -----------------------------------------------------------------------
    def _mangle(self, msg: can.Message) -> list[tuple[can.Message, int]]:
        """The frames (with their delay in ticks) that ``msg`` becomes on the faulty link."""
        s, rng = self._spec, self._rng
        if s.drop and rng.random() < s.drop:
            self.injected["dropped"] += 1
            return []
        if s.corrupt and rng.random() < s.corrupt and msg.dlc:
            data = bytearray(msg.data)
            data[rng.randrange(len(data))] ^= 1 << rng.randrange(8)
            msg = _copy(msg, data)
            self.injected["corrupted"] += 1
        delay = 0
        if s.delay and rng.random() < s.delay:
            delay = rng.randint(*s.delay_ticks)
            self.injected["delayed"] += 1
        out = [(msg, delay)]
        if s.duplicate and rng.random() < s.duplicate:
            out.append((_copy(msg, msg.data), delay))
            self.injected["duplicated"] += 1
        return out

    def _take_due(self, held: list[tuple[int, can.Message]]) -> can.Message | None:
        if held and held[0][0] <= self._tick():
            return held.pop(0)[1]
        return None

    def _release_tx(self) -> None:
        while self._tx_held and self._tx_held[0][0] <= self._tick():
            self._inner.send(self._tx_held.pop(0)[1])


def _hold(held: list[tuple[int, can.Message]], due_tick: int, msg: can.Message) -> None:
    """Keep ``held`` ordered by due tick (stable: equal ticks keep their order)."""
    held.append((due_tick, msg))
    held.sort(key=lambda item: item[0])


def _copy(msg: can.Message, data: Any) -> can.Message:
    return can.Message(
        arbitration_id=msg.arbitration_id,
        data=bytes(data),
        dlc=msg.dlc,
        is_extended_id=msg.is_extended_id,
        is_remote_frame=msg.is_remote_frame,
        is_error_frame=msg.is_error_frame,
        timestamp=msg.timestamp,
        channel=msg.channel,
    )
