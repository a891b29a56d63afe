"""The stateful half of the wire: alive-counter sequence checks and tick unwrapping.

AUTOSAR E2E Profile 2 style, per arbitration ID: the first frame is accepted; then
``delta = (counter - last) mod 16``; delta 0 is a ``CounterRepeatError``, delta above
``max_delta_counter`` a ``CounterJumpError``. A jumped frame is rejected but its counter
becomes the reference, so the stream resynchronises on the next frame (delta 1 from the
jumped one passes). Frames rejected by ``decode`` (bad CRC, ...) leave the state untouched.

Ticks: every tick on the wire is a plant tick (see protocol/README.md), so one reference is
shared by all messages: the last full tick seen. A frame's low tick bits (8, 12 or 16) are
unwrapped to the full tick nearest that reference (ties forward), never below 0. The first
frame, with no reference, gives its low bits as they are unless ``observe_tick`` or
``tick_ref`` supplied one.
"""

from __future__ import annotations

import can

from .codec import decode_entry
from .errors import CounterJumpError, CounterRepeatError
from .frames import Frame


class Receiver:
    """Decode plus per-ID counter checks plus tick unwrapping.

    Parameters
    ----------
    max_delta_counter : largest accepted counter increment (1: no frame may be lost; 2:
        one lost frame is tolerated, ...), 1..14.
    tick_ref : full tick to unwrap the first frame against, or None.
    """

    def __init__(self, max_delta_counter: int = 1, tick_ref: int | None = None) -> None:
        if not 1 <= max_delta_counter <= 14:
            raise ValueError(f"max_delta_counter must be in 1..14, got {max_delta_counter}")
        self.max_delta_counter = max_delta_counter
        self._tick_ref = tick_ref
        self._last_counter: dict[int, int] = {}

    @property
    def tick_ref(self) -> int | None:
        """The last full tick seen (None before the first frame)."""
        return self._tick_ref

    def observe_tick(self, tick: int) -> None:
        """Tell the receiver the current full tick (e.g. the plant's own) to unwrap against."""
        self._tick_ref = tick

    def reset(self) -> None:
        """Forget all counters and the tick reference (next frames count as first)."""
        self._last_counter.clear()
        self._tick_ref = None

    def unwrap(self, low_bits: int, bits: int) -> int:
        """The full tick whose low ``bits`` bits are ``low_bits``, nearest the reference."""
        ref = self._tick_ref
        if ref is None:
            return low_bits
        modulus = 1 << bits
        half = modulus >> 1
        delta = ((low_bits - ref + half) & (modulus - 1)) - half
        tick = ref + delta
        return tick + modulus if tick < 0 else tick

    def accept(self, msg: can.Message) -> Frame:
        """Decode ``msg``, check its alive counter, return it with the full tick.

        Raises
        ------
        ProtocolError
            Whatever ``decode`` raises, plus ``CounterRepeatError`` / ``CounterJumpError``.
        """
        entry, frame, counter = decode_entry(msg)
        # A frame that passed its CRC carries a trustworthy tick even if its counter is
        # out of sequence: unwrap it and move the reference, so a resync follows it.
        low = getattr(frame, entry.tick_field)
        tick = self.unwrap(low, entry.tick_bits)
        self._tick_ref = tick
        frame_id = entry.layout.frame_id
        last = self._last_counter.get(frame_id)
        self._last_counter[frame_id] = counter
        if last is not None:
            delta = (counter - last) & 0x0F
            if delta == 0:
                raise CounterRepeatError(f"{entry.layout.name}: counter {counter} repeated")
            if delta > self.max_delta_counter:
                raise CounterJumpError(
                    f"{entry.layout.name}: counter {last} -> {counter} "
                    f"(delta {delta} > {self.max_delta_counter})"
                )
        return frame if tick == low else entry.retick(frame, tick)


__all__ = ["Receiver"]
