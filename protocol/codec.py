"""The codec: ``encode(frame) -> can.Message``, ``decode(msg) -> frame``, ``quantize(frame)``.

The fast path is generated from the DBC at import (see :mod:`protocol.codegen`); the tests
prove it byte-identical to cantools' own ``encode_message`` / ``decode_message``.

Rules
-----
- A value is in range iff it rounds (``round``, half to even, as cantools does) onto a raw
  value within the DBC minimum/maximum. Out of range on encode is an ``EncodeRangeError``,
  never a silent clip (``protocol.saturate_torque`` clips for callers that want it); NaN and
  infinities are a ``NonFiniteError``.
- Encoder angles are circular: all of [-pi, pi) encodes, a value rounding onto +pi is sent
  as -pi (the same angle).
- Ticks: encode puts the low bits on the wire; ``decode`` returns those low bits as the
  tick (8 bits for angles, 12 for rates, 16 for commands and status); ``Receiver.accept``
  unwraps them to the full tick.
- ``decode`` raises only ``ProtocolError`` subclasses; anything unexpected is wrapped in
  ``DecodeError``. It does not check alive counters (``Receiver`` does).
"""

from __future__ import annotations

import math
import operator
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import can

from . import e2e
from .catalogue import MessageLayout, layouts
from .codegen import Binding, Crc, EnumField, IntField, Physical, TickBits, generate
from .errors import (
    CrcError,
    DecodeError,
    DlcError,
    EncodeError,
    EncodeRangeError,
    FrameTypeError,
    NonFiniteError,
    ProtocolError,
    RangeError,
    UnknownIdError,
)
from .frames import (
    FaultFlags,
    Frame,
    MeasurementAngles,
    MeasurementRates,
    Mode,
    Node,
    State,
    Status,
    TorqueCommand,
)

#: Which dataclass field each DBC signal carries: the only hand-written part of the codec.
BINDINGS: tuple[Binding, ...] = (
    Binding(
        "DSP_TorqueCmd",
        TorqueCommand,
        {
            "crc": Crc(),
            "counter": IntField("counter"),
            "mode": EnumField("mode", Mode),
            "tau_az_nm": Physical("tau_az_nm"),
            "tau_el_nm": Physical("tau_el_nm"),
            "tick_echo": TickBits("tick_echo"),
        },
        {},
    ),
    Binding(
        "PLANT_Angles",
        MeasurementAngles,
        {
            "crc": Crc(),
            "counter": TickBits("tick", 0),
            "tick_hi": TickBits("tick", 4),
            "q_az_rad": Physical("q_az_rad", circular=True),
            "q_el_rad": Physical("q_el_rad", circular=True),
        },
        {},
    ),
    Binding(
        "PLANT_Rates",
        MeasurementRates,
        {
            "crc": Crc(),
            "counter": TickBits("tick", 0),
            "omega_az_rad_s": Physical("omega_az_rad_s"),
            "omega_el_rad_s": Physical("omega_el_rad_s"),
            "tick": TickBits("tick", 0),
        },
        {},
    ),
    *(
        Binding(
            name,
            Status,
            {
                "crc": Crc(),
                "counter": IntField("counter"),
                "state": EnumField("state", State),
                "fault_flags": EnumField("fault_flags", FaultFlags),
                "tick": TickBits("tick"),
            },
            {"node": node},
        )
        for name, node in (("PLANT_Status", Node.PLANT), ("DSP_Status", Node.DSP))
    ),
)


class _Members(dict):  # type: ignore[type-arg]
    """raw int -> enum member, built on first use (an IntFlag has 65 536 of them)."""

    def __init__(self, enum: type) -> None:
        super().__init__()
        self.enum = enum

    def __missing__(self, raw: int) -> Any:
        member = self[raw] = self.enum(raw)
        return member


def _bad(message: str, field: str, value: object, lo: object, hi: object) -> EncodeError:
    if isinstance(value, float) and not math.isfinite(value):
        return NonFiniteError(f"{message}.{field} must be finite, got {value!r}")
    if hi is None:
        return EncodeRangeError(f"{message}.{field} must be >= {lo}, got {value!r}")
    return EncodeRangeError(f"{message}.{field} must be in [{lo}, {hi}], got {value!r}")


def _failure(message: str, frame: object, exc: Exception) -> EncodeError:
    for field in getattr(frame, "__dataclass_fields__", ()):
        value = getattr(frame, field, None)
        if isinstance(value, float) and not math.isfinite(value):
            return NonFiniteError(f"{message}.{field} must be finite, got {value!r}")
    return EncodeError(f"{message}: cannot encode {frame!r}: {exc}")


def _crc_error(message: str, got: int, expected: int) -> CrcError:
    return CrcError(f"{message}: CRC {got:#04x}, expected {expected:#04x}")


def _range_error(message: str, signal: str, raw: int, lo: object, hi: object) -> RangeError:
    if lo is None:
        return RangeError(f"{message}.{signal} = {raw} disagrees with the counter")
    return RangeError(f"{message}.{signal} raw {raw} beyond [{lo}, {hi}]")


#: The slots ``can.Message.__init__`` sets (python-can 4.x). The generated encoders set them
#: directly (half the cost of the constructor); if python-can's slots ever differ from this
#: list, they fall back to the constructor.
_MESSAGE_SLOTS = frozenset(
    {
        "timestamp", "arbitration_id", "is_extended_id", "is_remote_frame", "is_error_frame",
        "channel", "is_fd", "is_rx", "bitrate_switch", "error_state_indicator", "data", "dlc",
    }
)


def _fast_message_ok() -> bool:
    slots = set(getattr(can.Message, "__slots__", ())) - {"__weakref__"}
    return slots == _MESSAGE_SLOTS


def _namespace() -> dict[str, Any]:
    return {
        "_Message": can.Message,
        "_from_bytes": int.from_bytes,
        "_index": operator.index,
        "_round": round,
        "_new": object.__new__,
        "_bytearray": bytearray,
        "FAST_MESSAGE": _fast_message_ok(),
        "T16": e2e.TABLE16,
        "_bad": _bad,
        "_failure": _failure,
        "_crc_error": _crc_error,
        "_range_error": _range_error,
    }


def _build() -> tuple[str, dict[str, Any]]:
    ns = _namespace()
    sources = []
    all_layouts = layouts()
    for binding in BINDINGS:
        layout = all_layouts[binding.message]
        name = layout.name
        ns[f"D_{name}"] = tuple(data_id << 8 for data_id in layout.data_ids)
        ns[f"K_{name}"] = binding.frame_cls
        for field in binding.frame_cls.__dataclass_fields__:
            ns[f"S_{name}_{field}"] = getattr(binding.frame_cls, field).__set__
        for sig_name, role in binding.roles.items():
            if isinstance(role, EnumField):
                ns[f"M_{name}_{sig_name}"] = _Members(role.enum)
        for key, value in binding.constants.items():
            ns[f"C_{name}_{key}"] = value
        sources.append(generate(binding, layout))
    source = "\n".join(sources)
    exec(compile(source, "<protocol.codec generated>", "exec"), ns)  # noqa: S102
    return source, ns


_SOURCE, _NS = _build()


@dataclass(frozen=True)
class CodecEntry:
    """One message's generated codec: what :class:`protocol.Receiver` works with."""

    layout: MessageLayout
    binding: Binding
    decode: Callable[[bytes | bytearray], tuple[Any, int]]
    encode: Callable[[Any], can.Message]
    quantize: Callable[[Any], Any]
    retick: Callable[[Any, int], Any]
    tick_field: str
    tick_bits: int


def _tick_field(binding: Binding) -> str:
    (field,) = {role.field for role in binding.roles.values() if isinstance(role, TickBits)}
    return field


def _tick_bits(binding: Binding, layout: MessageLayout) -> int:
    """How many low tick bits the message carries."""
    return max(
        role.shift + layout.signal(name).length
        for name, role in binding.roles.items()
        if isinstance(role, TickBits)
    )


_BY_NAME: dict[str, CodecEntry] = {
    b.message: CodecEntry(
        layout=layouts()[b.message],
        binding=b,
        decode=_NS[f"dec_{b.message}"],
        encode=_NS[f"enc_{b.message}"],
        quantize=_NS[f"qnt_{b.message}"],
        retick=_NS[f"tck_{b.message}"],
        tick_field=_tick_field(b),
        tick_bits=_tick_bits(b, layouts()[b.message]),
    )
    for b in BINDINGS
}
_BY_ID: dict[int, CodecEntry] = {e.layout.frame_id: e for e in _BY_NAME.values()}
#: arbitration id -> (length, generated decoder): decode's hot path, two lookups fewer.
_FAST_BY_ID: dict[int, tuple[int, Callable[[bytes | bytearray], tuple[Any, int]]]] = {
    frame_id: (e.layout.length, e.decode) for frame_id, e in _BY_ID.items()
}
_STATUS_BY_NODE: dict[int, CodecEntry] = {
    b.constants["node"]: _BY_NAME[b.message] for b in BINDINGS if b.frame_cls is Status
}


def _status_entry(frame: Status) -> CodecEntry:
    entry = _STATUS_BY_NODE.get(frame.node) if isinstance(frame.node, int) else None
    if entry is None:
        raise EncodeError(f"Status.node must be a Node, got {frame.node!r}")
    return entry


_ENCODE: dict[type, Callable[[Any], can.Message]] = {
    b.frame_cls: _BY_NAME[b.message].encode for b in BINDINGS if b.frame_cls is not Status
}
_ENCODE[Status] = lambda frame: _status_entry(frame).encode(frame)
_QUANTIZE: dict[type, Callable[[Any], Any]] = {
    b.frame_cls: _BY_NAME[b.message].quantize for b in BINDINGS if b.frame_cls is not Status
}
_QUANTIZE[Status] = lambda frame: _status_entry(frame).quantize(frame)


def encode(frame: Frame) -> can.Message:
    """The classic 11-bit CAN frame carrying ``frame`` (DLC 8, E2E CRC and counter set).

    Raises
    ------
    EncodeError
        ``NonFiniteError`` for NaN/inf, ``EncodeRangeError`` for a value beyond the DBC
        range or a negative tick, plain ``EncodeError`` for anything that is not a frame.
    """
    try:
        fn = _ENCODE[frame.__class__]
    except KeyError:
        raise EncodeError(f"not a protocol frame: {frame!r}") from None
    return fn(frame)


def quantize(frame: Frame) -> Frame:
    """``frame`` with every physical value rounded exactly as the wire rounds it.

    Equal to ``decode(encode(frame))`` except that ticks stay full (as ``Receiver`` would
    unwrap them) and nothing is packed; raises what ``encode`` raises.
    """
    try:
        fn = _QUANTIZE[frame.__class__]
    except KeyError:
        raise EncodeError(f"not a protocol frame: {frame!r}") from None
    return fn(frame)


def decode_entry(msg: can.Message) -> tuple[CodecEntry, Any, int]:
    """(message entry, frame with the wire's tick bits, alive counter): for ``Receiver``."""
    try:
        if msg.is_remote_frame or msg.is_error_frame or msg.is_extended_id or msg.is_fd:
            raise _frame_type_error(msg)
        entry = _BY_ID.get(msg.arbitration_id)
        if entry is None:
            raise UnknownIdError(f"unknown arbitration id {msg.arbitration_id!r}")
        data = msg.data
        if msg.dlc != entry.layout.length or len(data) != entry.layout.length:
            raise _dlc_error(msg, entry)
        frame, counter = entry.decode(data)
        return entry, frame, counter
    except ProtocolError:
        raise
    except Exception as exc:  # never let anything else escape the codec
        raise DecodeError(f"cannot decode {msg!r}: {exc!r}") from exc


def decode(msg: can.Message) -> Frame:
    """The frame carried by ``msg`` (ticks are the wire's low bits; see module docstring).

    Raises
    ------
    ProtocolError
        ``FrameTypeError``, ``UnknownIdError``, ``DlcError``, ``CrcError``, ``RangeError``,
        or ``DecodeError`` for anything else; never another exception.
    """
    # The body of decode_entry, inlined: decode sits on the real-time path.
    try:
        if msg.is_remote_frame or msg.is_error_frame or msg.is_extended_id or msg.is_fd:
            raise _frame_type_error(msg)
        fast = _FAST_BY_ID.get(msg.arbitration_id)
        if fast is None:
            raise UnknownIdError(f"unknown arbitration id {msg.arbitration_id!r}")
        length, decode_payload = fast
        data = msg.data
        if msg.dlc != length or len(data) != length:
            raise _dlc_error(msg, _BY_ID[msg.arbitration_id])
        return decode_payload(data)[0]  # type: ignore[no-any-return]
    except ProtocolError:
        raise
    except Exception as exc:  # never let anything else escape the codec
        raise DecodeError(f"cannot decode {msg!r}: {exc!r}") from exc


def _frame_type_error(msg: can.Message) -> FrameTypeError:
    return FrameTypeError(
        f"not a classic 11-bit data frame: id {msg.arbitration_id!r} "
        f"remote={msg.is_remote_frame} error={msg.is_error_frame} "
        f"extended={msg.is_extended_id} fd={msg.is_fd}"
    )


def _dlc_error(msg: can.Message, entry: CodecEntry) -> DlcError:
    return DlcError(
        f"{entry.layout.name}: dlc {msg.dlc}, {len(msg.data)} data bytes, "
        f"expected {entry.layout.length}"
    )


def generated_source() -> str:
    """The Python source the codec compiled from the DBC (for reading and debugging)."""
    return _SOURCE


def message_name(frame: Frame) -> str:
    """The DBC message name that carries ``frame``."""
    if isinstance(frame, Status):
        return _status_entry(frame).layout.name
    for b in BINDINGS:
        if b.frame_cls is frame.__class__:
            return b.message
    raise EncodeError(f"not a protocol frame: {frame!r}")


__all__ = ["BINDINGS", "CodecEntry", "decode", "decode_entry", "encode", "generated_source",
           "message_name", "quantize"]
