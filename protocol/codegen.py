"""Generate the fast codec's Python source from the DBC layouts.

For each message this writes four small straight-line functions: ``enc_<name>(frame)``
(validate, round, pack into one 64-bit int, CRC, ``can.Message``), ``dec_<name>(data)``
(one ``int.from_bytes``, CRC check, shifts and masks, raw range checks, the frame),
``qnt_<name>(frame)`` (the encoder's validation and rounding, then the decoder's scaling,
without bytes) and ``tck_<name>(frame, tick)`` (the frame with its tick replaced).

Bit positions, widths, signedness, scales, offsets, bounds and data IDs all come from
:mod:`protocol.catalogue`, i.e. from the DBC; the only hand-written input is the
*binding*: which dataclass field a signal carries. The text is compiled once at import
(the way ``collections.namedtuple`` builds its classes); ``protocol.generated_source()``
returns it for reading. The CRC runs two bytes per table lookup (``e2e.TABLE16``)
straight off the packed int.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .catalogue import MessageLayout, SignalLayout


@dataclass(frozen=True)
class Crc:
    """The Profile 2 CRC byte (computed, never a field)."""


@dataclass(frozen=True)
class IntField:
    """An integer field with the DBC's range (the alive counter of commands and status)."""

    field: str


@dataclass(frozen=True)
class EnumField:
    """An IntEnum / IntFlag field; decode looks the member up in ``members``."""

    field: str
    enum: type


@dataclass(frozen=True)
class TickBits:
    """Bits ``shift ..`` of a full tick field; only the low bits go on the wire."""

    field: str
    shift: int = 0


@dataclass(frozen=True)
class Physical:
    """A float in SI units: raw = round((phys - offset) / scale), phys = raw*scale + offset.

    ``circular``: an angle over exactly one turn; a value that rounds onto +half-range is the
    same angle as -half-range and wraps there (so the whole [-pi, pi) encodes).
    """

    field: str
    circular: bool = False


Role = Crc | IntField | EnumField | TickBits | Physical


@dataclass(frozen=True)
class Binding:
    """How one frame class maps onto one DBC message."""

    message: str
    frame_cls: type
    roles: dict[str, Role]
    constants: dict[str, object]


def _raw_expr(sig: SignalLayout) -> str:
    """The raw signal value extracted from the packed int ``v`` (sign-extended)."""
    expr = f"((v >> {sig.start_bit}) & {sig.mask:#x})" if sig.start_bit else f"(v & {sig.mask:#x})"
    if sig.start_bit + sig.length == 64:
        expr = f"(v >> {sig.start_bit})"
    if sig.is_signed:
        half = 1 << (sig.length - 1)
        expr = f"(({expr} ^ {half:#x}) - {half:#x})"
    return expr


def _scaled(raw: str, sig: SignalLayout) -> str:
    expr = f"{raw} * {sig.scale!r}"
    return f"{expr} + {sig.offset!r}" if sig.offset else expr


def _to_raw(value: str, sig: SignalLayout) -> str:
    num = f"({value} - {sig.offset!r})" if sig.offset else value
    return f"_round({num} / {sig.scale!r})"


def _crc_lines(layout: MessageLayout, counter_expr: str) -> list[str]:
    """CRC-8H2F over payload bytes 1..N-1 and the data ID, two bytes per lookup -> ``c``."""
    n = layout.length
    if n % 2:
        raise ValueError(f"{layout.name}: the generated CRC wants an even length, got {n}")
    lines = []
    prev = "0xff"
    for first in range(1, n, 2):
        if first + 1 < n:
            word = f"((v >> {8 * first}) & 0xffff)"
            if first + 2 == n and n == 8:
                word = f"(v >> {8 * first})"
        else:
            word = f"((v >> {8 * first}) | D_{layout.name}[{counter_expr}])"
        lines.append(f"c = T16[{word} ^ {prev}]")
        prev = "c"
    lines.append("c ^= 0xff")
    return lines


def _validation(binding: Binding, layout: MessageLayout) -> tuple[list[str], dict[str, str]]:
    """Lines reading and checking every field of ``f``; returns raw expressions per signal."""
    name = layout.name
    body = ["try:"]
    checks: list[str] = []
    raw: dict[str, str] = {}
    seen_ticks: set[str] = set()
    for sig in layout.signals:
        role = binding.roles[sig.name]
        if isinstance(role, Crc):
            continue
        if isinstance(role, TickBits):
            var = f"x_{role.field}"
            if role.field not in seen_ticks:
                seen_ticks.add(role.field)
                body.append(f"    {var} = _index(f.{role.field})")
                checks.append(
                    f"if {var} < 0: raise _bad({name!r}, {role.field!r}, {var}, 0, None)"
                )
            shifted = f"({var} >> {role.shift})" if role.shift else var
            raw[sig.name] = f"({shifted} & {sig.mask:#x})"
        elif isinstance(role, IntField | EnumField):
            var = f"x_{role.field}"
            body.append(f"    {var} = _index(f.{role.field})")
            checks.append(
                f"if not {sig.raw_min} <= {var} <= {sig.raw_max}: "
                f"raise _bad({name!r}, {role.field!r}, {var}, {sig.raw_min}, {sig.raw_max})"
            )
            raw[sig.name] = var
        elif isinstance(role, Physical):
            var = f"r_{role.field}"
            body.append(f"    {var} = {_to_raw('f.' + role.field, sig)}")
            hi = sig.raw_max
            if role.circular:
                turn = sig.scale * (1 << sig.length)
                if not (sig.full_width and math.isclose(turn, 2 * math.pi, rel_tol=1e-12)):
                    raise ValueError(f"{name}.{sig.name}: a circular signal must span 2*pi")
                hi = sig.raw_max + 1
            top = -sig.minimum if role.circular else sig.maximum
            checks.append(
                f"if not {sig.raw_min} <= {var} <= {hi}: raise _bad({name!r}, "
                f"{role.field!r}, f.{role.field}, {sig.minimum!r}, {top!r})"
            )
            raw[sig.name] = f"({var} & {sig.mask:#x})"
        else:  # pragma: no cover - the binding is static
            raise TypeError(f"{name}.{sig.name}: unknown role {role!r}")
    body.append("except (TypeError, ValueError, OverflowError, AttributeError) as exc:")
    body.append(f"    raise _failure({name!r}, f, exc) from None")
    return body + checks, raw


def _encoder(binding: Binding, layout: MessageLayout) -> str:
    lines, raw = _validation(binding, layout)
    parts = []
    for sig in layout.signals:
        if sig.name in raw:
            shift = f" << {sig.start_bit}" if sig.start_bit else ""
            parts.append(f"({raw[sig.name]}{shift})")
    lines.append("v = " + " | ".join(parts))
    lines += _crc_lines(layout, raw["counter"])
    lines += _message(layout, f"(v | c).to_bytes({layout.length}, 'little')")
    return _function(f"enc_{layout.name}", "f", lines)


def _field_order(binding: Binding) -> list[str]:
    return list(binding.frame_cls.__dataclass_fields__)  # type: ignore[attr-defined]


def _quantizer(binding: Binding, layout: MessageLayout) -> str:
    lines, _raw = _validation(binding, layout)
    values: dict[str, str] = {}
    for sig in layout.signals:
        role = binding.roles[sig.name]
        if isinstance(role, TickBits | IntField):
            values[role.field] = f"x_{role.field}"
        elif isinstance(role, EnumField):
            values[role.field] = f"M_{layout.name}_{sig.name}[x_{role.field}]"
        elif isinstance(role, Physical):
            var = f"r_{role.field}"
            if role.circular:
                half = 1 << (sig.length - 1)
                var = f"((({var} + {half:#x}) & {sig.mask:#x}) - {half:#x})"
            values[role.field] = _scaled(var, sig)
    for key in binding.constants:
        values[key] = f"C_{layout.name}_{key}"
    lines += _construct(binding, layout, values)
    lines.append("return o")
    return _function(f"qnt_{layout.name}", "f", lines)


def _decoder(binding: Binding, layout: MessageLayout) -> str:
    name = layout.name
    lines = ["v = _from_bytes(data, 'little')"]
    counter = _raw_expr(layout.signal("counter"))
    lines.append(f"k = {counter}")
    lines += _crc_lines(layout, "k")
    lines.append(f"if c != (v & 0xff): raise _crc_error({name!r}, v & 0xff, c)")
    values: dict[str, str] = {}
    ticks: dict[str, list[tuple[str, SignalLayout, int]]] = {}
    for sig in layout.signals:
        role = binding.roles[sig.name]
        if isinstance(role, Crc):
            continue
        var = "k" if sig.name == "counter" else f"r_{sig.name}"
        if var != "k":
            lines.append(f"{var} = {_raw_expr(sig)}")
        if not sig.full_width:
            lines.append(
                f"if not {sig.raw_min} <= {var} <= {sig.raw_max}: "
                f"raise _range_error({name!r}, {sig.name!r}, {var}, {sig.raw_min}, {sig.raw_max})"
            )
        if isinstance(role, TickBits):
            ticks.setdefault(role.field, []).append((var, sig, role.shift))
        elif isinstance(role, IntField):
            values[role.field] = var
        elif isinstance(role, EnumField):
            values[role.field] = f"M_{name}_{sig.name}[{var}]"
        elif isinstance(role, Physical):
            values[role.field] = _scaled(var, sig)
    for field, pieces in ticks.items():
        # Several signals may carry bits of one tick (PLANT_Rates: counter = tick mod 16);
        # where they overlap they must agree.
        for i, (var_a, sig_a, sh_a) in enumerate(pieces):
            for var_b, sig_b, sh_b in pieces[i + 1 :]:
                lo = max(sh_a, sh_b)
                hi = min(sh_a + sig_a.length, sh_b + sig_b.length)
                if lo < hi:
                    overlap = ((1 << (hi - lo)) - 1) << lo
                    lines.append(
                        f"if (({var_a} << {sh_a}) ^ ({var_b} << {sh_b})) & {overlap:#x}: "
                        f"raise _range_error({name!r}, {sig_b.name!r}, {var_b}, None, None)"
                    )
        values[field] = " | ".join(f"({v} << {s})" if s else v for v, _sig, s in pieces)
    for key in binding.constants:
        values[key] = f"C_{name}_{key}"
    lines += _construct(binding, layout, values)
    lines.append("return o, k")
    return _function(f"dec_{name}", "data", lines)


def _construct(binding: Binding, layout: MessageLayout, values: dict[str, str]) -> list[str]:
    """Build the frozen slots dataclass ``o`` from ``values`` without its ``__init__``.

    ``object.__new__`` plus the slot descriptors' ``__set__`` is what the frozen
    ``__init__`` does through ``object.__setattr__``, at about half the cost.
    """
    lines = [f"o = _new(K_{layout.name})"]
    for field in _field_order(binding):
        lines.append(f"S_{layout.name}_{field}(o, {values[field]})")
    return lines


def _reticker(binding: Binding, layout: MessageLayout) -> str:
    """``tck_<name>(f, tick)``: ``f`` with its tick field replaced (Receiver's unwrapping)."""
    tick_fields = {r.field for r in binding.roles.values() if isinstance(r, TickBits)}
    if len(tick_fields) != 1:
        raise ValueError(f"{layout.name}: exactly one tick field expected, got {tick_fields}")
    (tick_field,) = tick_fields
    values = {field: f"f.{field}" for field in _field_order(binding)}
    values[tick_field] = "tick"
    return _function(
        f"tck_{layout.name}", "f, tick", [*_construct(binding, layout, values), "return o"]
    )


def _message(layout: MessageLayout, data: str) -> list[str]:
    """Build the ``can.Message`` ``m`` (fast: slots set directly; see codec._FAST_MESSAGE)."""
    return [
        "if FAST_MESSAGE:",
        "    m = _new(_Message)",
        "    m.timestamp = 0.0",
        f"    m.arbitration_id = {layout.frame_id:#x}",
        "    m.is_extended_id = False",
        "    m.is_remote_frame = False",
        "    m.is_error_frame = False",
        "    m.channel = None",
        "    m.is_fd = False",
        "    m.is_rx = True",
        "    m.bitrate_switch = False",
        "    m.error_state_indicator = False",
        f"    m.data = _bytearray({data})",
        f"    m.dlc = {layout.length}",
        "    return m",
        f"return _Message(arbitration_id={layout.frame_id:#x}, is_extended_id=False, "
        f"dlc={layout.length}, data={data})",
    ]


def _function(name: str, arg: str, lines: list[str]) -> str:
    return f"def {name}({arg}):\n" + "".join(f"    {line}\n" for line in lines)


def check_binding(binding: Binding, layout: MessageLayout) -> None:
    """The binding covers exactly the DBC's signals and the frame's fields."""
    signals = {sig.name for sig in layout.signals}
    if set(binding.roles) != signals:
        raise ValueError(
            f"{layout.name}: binding signals {sorted(binding.roles)} != DBC {sorted(signals)}"
        )
    if not isinstance(binding.roles.get("crc"), Crc) or "counter" not in binding.roles:
        raise ValueError(f"{layout.name}: needs a crc and a counter signal")
    covered = {r.field for r in binding.roles.values() if not isinstance(r, Crc)}
    covered |= set(binding.constants)
    fields = set(_field_order(binding))
    if covered != fields:
        raise ValueError(f"{layout.name}: binding fields {sorted(covered)} != {sorted(fields)}")


def generate(binding: Binding, layout: MessageLayout) -> str:
    """Source of ``enc_``, ``dec_`` and ``qnt_`` for one message."""
    check_binding(binding, layout)
    return "\n".join(
        [
            _encoder(binding, layout),
            _decoder(binding, layout),
            _quantizer(binding, layout),
            _reticker(binding, layout),
        ]
    )


__all__ = [
    "Binding",
    "Crc",
    "EnumField",
    "IntField",
    "Physical",
    "Role",
    "TickBits",
    "check_binding",
    "generate",
]
