"""The codec's rejections: one class per reason, each with a short stable ``reason`` string.

The bridge counts rejected frames by ``exc.reason``; the strings are part of the API and do
not change. Nothing but a :class:`ProtocolError` ever leaves ``protocol.encode``,
``protocol.decode`` or ``Receiver.accept``.
"""

from __future__ import annotations


class ProtocolError(Exception):
    """Base of every error the codec raises."""

    reason: str = "protocol_error"


class EncodeError(ProtocolError):
    """A frame cannot be put on the wire (not a frame, wrong type, bad value)."""

    reason = "encode_invalid"


class NonFiniteError(EncodeError):
    """A physical value to encode is NaN or infinite."""

    reason = "non_finite"


class EncodeRangeError(EncodeError):
    """A value to encode lies beyond the DBC's [minimum, maximum] (no silent clipping)."""

    reason = "encode_out_of_range"


class DecodeError(ProtocolError):
    """A received object could not be decoded for a reason no other class covers."""

    reason = "malformed"


class UnknownIdError(DecodeError):
    """The arbitration ID is not one of the catalogue's messages."""

    reason = "unknown_id"


class DlcError(DecodeError):
    """DLC (or data length) differs from the message's length in the DBC."""

    reason = "wrong_dlc"


class CrcError(DecodeError):
    """The E2E Profile 2 CRC does not match the payload and data ID."""

    reason = "bad_crc"


class RangeError(DecodeError):
    """A decoded raw value lies beyond the DBC's minimum/maximum (or is inconsistent)."""

    reason = "out_of_range"


class FrameTypeError(DecodeError):
    """Remote frame, error frame, extended (29-bit) ID or CAN FD frame."""

    reason = "remote_or_error_frame"


class CounterError(ProtocolError):
    """The E2E alive counter sequence is broken (raised by ``Receiver``, not ``decode``)."""

    reason = "counter_error"


class CounterRepeatError(CounterError):
    """Same alive counter as the previous accepted frame of this ID (delta 0)."""

    reason = "counter_repeat"


class CounterJumpError(CounterError):
    """Alive counter advanced by more than ``max_delta_counter`` (frames lost)."""

    reason = "counter_jump"


__all__ = [
    "CounterError",
    "CounterJumpError",
    "CounterRepeatError",
    "CrcError",
    "DecodeError",
    "DlcError",
    "EncodeError",
    "EncodeRangeError",
    "FrameTypeError",
    "NonFiniteError",
    "ProtocolError",
    "RangeError",
    "UnknownIdError",
]
