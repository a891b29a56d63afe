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
from dataclasses import dataclass, fields
from typing import Any

import can

from hil.errors import ConfigError

DIRECTIONS = ("rx", "tx", "both")


@dataclass(frozen=True)
class FaultSpec:
    """What to inject. Probabilities in [0, 1]; delays in plant ticks."""

    drop: float = 0.0
    delay: float = 0.0
    delay_ticks: tuple[int, int] = (1, 5)
    duplicate: float = 0.0
    corrupt: float = 0.0
    direction: str = "both"
    seed: int = 0
    dsp_stall_at_s: float | None = None
    dsp_stall_for_s: float = 1.0
    dsp_kill_at_s: float | None = None

    def __post_init__(self) -> None:
        for name in ("drop", "delay", "duplicate", "corrupt"):
            p = getattr(self, name)
            if not 0.0 <= p <= 1.0:
                raise ConfigError(f"--faults {name} is a probability in [0, 1], got {p}")
        lo, hi = self.delay_ticks
        if not 1 <= lo <= hi:
            raise ConfigError(
                f"--faults delay_ticks must be N or N-M with 1 <= N <= M, got {lo}-{hi}"
            )
        if self.direction not in DIRECTIONS:
            raise ConfigError(
                f"--faults direction must be one of {', '.join(DIRECTIONS)}, got {self.direction!r}"
            )
        if self.dsp_stall_for_s <= 0:
            raise ConfigError(f"--faults dsp_stall_for_s must be > 0, got {self.dsp_stall_for_s}")

    @property
    def on_bus(self) -> bool:
        return any((self.drop, self.delay, self.duplicate, self.corrupt))

    def as_dict(self) -> dict[str, Any]:
        return {f.name: getattr(self, f.name) for f in fields(self)}


def parse_faults(text: str | None) -> FaultSpec:
    """``key=value,key=value`` (see module docstring), or a YAML file of the same keys
    (``faults.yaml``: ``drop: 0.01`` ...) -> FaultSpec; one-line errors."""
    if not text:
        return FaultSpec()
    if text.endswith((".yaml", ".yml")):
        return _faults_from_yaml(text)
    kwargs: dict[str, Any] = {}
    known = {f.name: f for f in fields(FaultSpec)}
    for item in text.split(","):
        item = item.strip()
        if not item:
            continue
        key, sep, value = item.partition("=")
        key = key.strip()
        if not sep or key not in known:
            raise ConfigError(f"--faults: unknown item {item!r} (known: {', '.join(known)})")
        try:
            if key == "delay_ticks":
                lo, _, hi = value.partition("-")
                kwargs[key] = (int(lo), int(hi or lo))
            elif key == "direction":
                kwargs[key] = value.strip()
            elif key == "seed":
                kwargs[key] = int(value)
            else:
                kwargs[key] = float(value)
        except ValueError:
            raise ConfigError(f"--faults: {key} needs a number, got {value!r}") from None
    return FaultSpec(**kwargs)


def _faults_from_yaml(path_text: str) -> FaultSpec:
    from pathlib import Path

    from hil.config import check_keys, load_yaml

    path = Path(path_text)
    if not path.is_file():
        raise ConfigError(f"{path}: no such fault file")
    data = load_yaml(path)
    check_keys(data, {f.name for f in fields(FaultSpec)}, "", path)
    if "delay_ticks" in data:
        ticks = data["delay_ticks"]
        data["delay_ticks"] = tuple(ticks) if isinstance(ticks, list) else (ticks, ticks)
    try:
        return FaultSpec(**data)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{path}: {exc}") from None
    except ConfigError as exc:
        raise ConfigError(f"{path}: {str(exc).removeprefix('--faults ')}") from None


class FaultyBus(can.BusABC):
    """Wraps ``inner`` and injects the bus faults of ``spec``; counts what it did."""

    def __init__(self, inner: can.BusABC, spec: FaultSpec, tick: Callable[[], int]) -> None:
        self._inner = inner
        self._spec = spec
        self._tick = tick
        self._rng = random.Random(spec.seed)
        self._rx_held: list[tuple[int, can.Message]] = []
        self._tx_held: list[tuple[int, can.Message]] = []
        self.injected = {"dropped": 0, "delayed": 0, "duplicated": 0, "corrupted": 0}
        super().__init__(channel=getattr(inner, "channel_info", "faulty"))
        self.channel_info = f"faulty({getattr(inner, 'channel_info', inner)})"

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

    def recv(self, timeout: float | None = None) -> can.Message | None:
        """One attempt: a frame the link dropped returns None instead of waiting again.

        ``BusABC.recv`` would retry until ``timeout`` on the wall clock, hiding the drop
        from a loop that waits on its own (possibly fake) clock; the loop polls again.
        """
        msg, _ = self._recv_internal(timeout)
        return msg

    def shutdown(self) -> None:
        super().shutdown()
        self._inner.shutdown()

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
