"""Generate the kit's E2E and message metadata in C (dspkit_proto.h / .c) from protocol/.

Everything is read at generation time: IDs, lengths, senders, cycle times, signal bit
widths and DBC ranges from :func:`protocol.catalogue.layouts` (the DBC), the E2E Profile 2
data-ID lists from the DBC attribute ``E2E_DataIDList``, the CRC-8H2F table and constants
from :mod:`protocol.e2e`, which signals carry the tick and how many bits of it (8, 12, 16)
and which counters follow the tick from :data:`protocol.codec.BINDINGS`, the rejection
reasons from the classes of :mod:`protocol.errors`, the enums from :mod:`protocol.frames`.
Nothing about the wire is written down here.

The generated check function of each message mirrors the generated Python decoder of
:mod:`protocol.codegen` (``dec_<name>``): CRC first, then the raw ranges of the signals that
do not fill their bits, then the agreement of tick bits carried twice (PLANT_Rates:
counter = tick mod 16), all ``out_of_range``.
"""

from __future__ import annotations

from dataclasses import dataclass

from cantools.database.can.c_source import camel_to_snake_case

import protocol
from protocol import e2e, errors
from protocol.catalogue import MessageLayout, SignalLayout, layouts
from protocol.codec import BINDINGS
from protocol.codegen import Binding, IntField, Physical, TickBits

from .cgen import banner, c_real

DB_NAME = "stabilizer"  # cantools' database name: stabilizer.h, struct stabilizer_<msg>_t

#: The decode-side rejections in the order of the C enum (1..), from protocol.errors, plus
#: the software DSP's own (hil/loop/dsp_side.py counts a DSP frame on its input this way).
REJECTIONS: tuple[str, ...] = (
    errors.UnknownIdError.reason,
    errors.DlcError.reason,
    errors.CrcError.reason,
    errors.RangeError.reason,
    errors.FrameTypeError.reason,
    errors.DecodeError.reason,
    errors.CounterRepeatError.reason,
    errors.CounterJumpError.reason,
    "wrong_sender",
)

COUNTER_TICK, COUNTER_SEQUENCE = "DSPKIT_COUNTER_TICK", "DSPKIT_COUNTER_SEQUENCE"


@dataclass(frozen=True)
class MessageSpec:
    """One message as the C kit needs it."""

    layout: MessageLayout
    binding: Binding

    @property
    def snake(self) -> str:
        return camel_to_snake_case(self.layout.name)

    @property
    def macro(self) -> str:
        return f"DSPKIT_MSG_{self.snake.upper()}"

    @property
    def struct(self) -> str:
        return f"struct {DB_NAME}_{self.snake}_t"

    def tick_pieces(self) -> list[tuple[SignalLayout, int]]:
        """(signal, shift) of every signal carrying bits of the tick."""
        return [
            (self.layout.signal(name), role.shift)
            for name, role in self.binding.roles.items()
            if isinstance(role, TickBits)
        ]

    @property
    def tick_bits(self) -> int:
        return max(shift + sig.length for sig, shift in self.tick_pieces())

    @property
    def counter_rule(self) -> str:
        """The alive counter is part of the tick (tick mod 16) or counts frames sent."""
        role = self.binding.roles["counter"]
        if isinstance(role, TickBits):
            return COUNTER_TICK
        if isinstance(role, IntField):
            return COUNTER_SEQUENCE
        raise ValueError(f"{self.layout.name}: counter role {role!r} is neither")


def message_specs() -> list[MessageSpec]:
    """Every message of the codec, in the DBC's order."""
    by_name = {b.message: b for b in BINDINGS}
    return [MessageSpec(layout, by_name[name]) for name, layout in layouts().items()]


def reason_macro(reason: str) -> str:
    return f"DSPKIT_REJ_{reason.upper()}"


def _field(sig: SignalLayout) -> str:
    return camel_to_snake_case(sig.name)


def _enum_defines(prefix: str, enum: type) -> list[str]:
    return [f"#define {prefix}_{m.name} {int(m)}u" for m in enum]  # type: ignore[attr-defined]


def _physical_defines(spec: MessageSpec) -> list[str]:
    out = []
    for name, role in spec.binding.roles.items():
        if not isinstance(role, Physical):
            continue
        sig = spec.layout.signal(name)
        base = f"DSPKIT_{spec.snake.upper()}_{_field(sig).upper()}"
        out += [
            f"#define {base}_SCALE {c_real(sig.scale)}",
            f"#define {base}_OFFSET {c_real(sig.offset)}",
            f"#define {base}_MIN {c_real(sig.minimum)}",
            f"#define {base}_MAX {c_real(sig.maximum)}",
        ]
    return out


def header(specs: list[MessageSpec]) -> str:
    lines = [
        banner("dspkit_proto.h - message table, E2E Profile 2, rejection reasons.",
               "protocol/stabilizer.dbc and protocol/ (codec bindings, e2e, errors, frames)"),
        "#ifndef DSPKIT_PROTO_H",
        "#define DSPKIT_PROTO_H",
        "",
        "#include <stdint.h>",
        "",
        '#include "dspkit_real.h"',
        f'#include "{DB_NAME}.h"',
        "",
        f"#define DSPKIT_N_MESSAGES {len(specs)}",
    ]
    lines += [f"#define {s.macro} {i}" for i, s in enumerate(specs)]
    lines += ["", "/* nodes of the DBC (protocol.Node) */"]
    lines += _enum_defines("DSPKIT_NODE", protocol.Node)
    lines += ["", "/* DSP_TorqueCmd.mode (protocol.Mode), *_Status.state (protocol.State) */"]
    lines += _enum_defines("DSPKIT_MODE", protocol.Mode)
    lines += _enum_defines("DSPKIT_STATE", protocol.State)
    lines += ["", "/* *_Status.fault_flags bits (protocol.FaultFlags) */"]
    lines += [
        f"#define DSPKIT_FAULT_{m.name} {int(m):#06x}u"
        for m in protocol.FaultFlags
        if int(m)
    ]
    lines += ["", "/* rejection reasons: protocol.errors reason strings (dspkit_reason_names) */",
              "#define DSPKIT_OK 0"]
    lines += [f"#define {reason_macro(r)} {i}" for i, r in enumerate(REJECTIONS, start=1)]
    lines += [f"#define DSPKIT_N_REASONS {len(REJECTIONS) + 1}", ""]
    lines += [
        "/* CRC-8H2F of AUTOSAR E2E Profile 2 (protocol/e2e.py) */",
        f"#define DSPKIT_CRC8H2F_POLY {e2e.CRC8H2F_POLY:#04x}u",
        f"#define DSPKIT_CRC8H2F_INIT {e2e.CRC8H2F_INIT:#04x}u",
        f"#define DSPKIT_CRC8H2F_XOR_OUT {e2e.CRC8H2F_XOR_OUT:#04x}u",
        f"#define DSPKIT_CRC8H2F_CHECK {e2e.CRC8H2F_CHECK:#04x}u  /* CRC of \"123456789\" */",
        "",
        "/* alive counter rules: = tick mod 16 (measurements) or +1 per frame sent */",
        f"#define {COUNTER_TICK} 0u",
        f"#define {COUNTER_SEQUENCE} 1u",
        "",
        "typedef struct {",
        "    uint16_t frame_id;",
        "    uint8_t length;         /* DLC */",
        "    uint8_t sender;         /* DSPKIT_NODE_* */",
        "    uint8_t cycle_time_ms;  /* GenMsgCycleTime */",
        "    uint8_t tick_bits;      /* low tick bits the frame carries */",
        "    uint8_t counter_rule;   /* DSPKIT_COUNTER_* */",
        "    const uint8_t *data_ids;    /* E2E_DataIDList[counter], 16 entries */",
        "} dspkit_message_t;",
        "",
        "extern const dspkit_message_t dspkit_messages[DSPKIT_N_MESSAGES];",
        "extern const char *const dspkit_reason_names[DSPKIT_N_REASONS];",
        "extern const uint8_t dspkit_crc8h2f_table[256];",
        "",
        "/* cantools' unpacked structs, one of each message */",
        "typedef union {",
    ]
    lines += [f"    {s.struct} {s.snake};" for s in specs]
    lines += [
        "} dspkit_unpacked_t;",
        "",
        "/* Index into dspkit_messages of an arbitration ID, or -1. */",
        "int dspkit_message_index(uint32_t frame_id);",
        "/* CRC-8H2F over data[1..length-1] and DataIDList[data[1] & 0xF]. */",
        "uint8_t dspkit_p02_crc(const uint8_t *data, uint8_t length, const uint8_t *data_ids);",
        "/* Check a frame of message idx (length already checked): CRC, DBC ranges, the tick",
        " * bits carried twice; 0 and the unpacked signals, its low tick bits and its alive",
        " * counter, or a DSPKIT_REJ_* reason. */",
        "int dspkit_check(int idx, const uint8_t *data, dspkit_unpacked_t *out,",
        "                 uint32_t *tick_low, uint8_t *counter);",
        "/* Pack message idx from *in (its crc field ignored) and protect it: the E2E P02 CRC",
        " * into byte 0. Returns the length, or -1 for an unknown idx. */",
        "int dspkit_encode(int idx, const dspkit_unpacked_t *in, uint8_t *data);",
        "/* Test support (the linker drops them from firmware): the raw signals of message",
        " * idx in DBC order, to / from int32 (returns the number of signals, or -1). */",
        "int dspkit_fields_get(int idx, const dspkit_unpacked_t *m, int32_t *out);",
        "int dspkit_fields_set(int idx, const int32_t *in, dspkit_unpacked_t *m);",
        "",
        "/* physical signals: phys = raw * SCALE + OFFSET, DBC range [MIN, MAX] */",
    ]
    for s in specs:
        lines += _physical_defines(s)
    lines += ["", "#endif /* DSPKIT_PROTO_H */", ""]
    return "\n".join(lines)


def _check_fn(spec: MessageSpec) -> list[str]:
    name, layout = spec.snake, spec.layout
    lines = [
        f"/* {layout.name} (0x{layout.frame_id:03X}): protocol.codegen dec_{layout.name} */",
        f"static int check_{name}(const uint8_t *data, dspkit_unpacked_t *out,",
        "                        uint32_t *tick_low, uint8_t *counter)",
        "{",
        f"    {spec.struct} *m = &out->{name};",
        f"    if (dspkit_p02_crc(data, {layout.length}u, data_ids_{name}) != (data[0] & 0xFFu)) {{",
        f"        return {reason_macro(errors.CrcError.reason)};",
        "    }",
        f"    (void){DB_NAME}_{name}_unpack(m, data, {layout.length}u);",
    ]
    conds = []
    for sig in layout.signals:
        if sig.full_width:
            continue
        f = f"m->{_field(sig)}"
        if sig.raw_min > sig.width_min:
            conds.append(f"{f} < {sig.raw_min}")
        if sig.raw_max < sig.width_max:
            conds.append(f"{f} > {sig.raw_max}")
    pieces = spec.tick_pieces()
    for i, (sig_a, sh_a) in enumerate(pieces):
        for sig_b, sh_b in pieces[i + 1:]:
            lo, hi = max(sh_a, sh_b), min(sh_a + sig_a.length, sh_b + sig_b.length)
            if lo < hi:
                overlap = ((1 << (hi - lo)) - 1) << lo
                conds.append(
                    f"(((uint32_t)m->{_field(sig_a)} << {sh_a}) ^ "
                    f"((uint32_t)m->{_field(sig_b)} << {sh_b})) & {overlap:#x}u"
                )
    if conds:
        lines.append("    if (" + "\n        || ".join(conds) + ") {")
        lines += [f"        return {reason_macro(errors.RangeError.reason)};", "    }"]
    tick = " | ".join(f"((uint32_t)m->{_field(sig)} << {sh})" for sig, sh in pieces)
    lines += [
        f"    *tick_low = ({tick}) & {(1 << spec.tick_bits) - 1:#x}u;",
        "    *counter = (uint8_t)(m->counter & 0x0Fu);",
        "    return 0;",
        "}",
        "",
    ]
    return lines


def source(specs: list[MessageSpec]) -> str:
    lines = [
        banner("dspkit_proto.c - message table, E2E Profile 2 CRC and the receive checks.",
               "protocol/stabilizer.dbc and protocol/ (codec bindings, e2e, errors)"),
        '#include "dspkit_proto.h"',
        "",
        "const uint8_t dspkit_crc8h2f_table[256] = {",
    ]
    table = e2e.TABLE
    for row in range(0, 256, 12):
        lines.append("    " + ", ".join(f"0x{v:02X}" for v in table[row:row + 12]) + ",")
    lines += ["};", ""]
    for s in specs:
        ids = ", ".join(f"0x{v:02X}" for v in s.layout.data_ids)
        lines.append(f"static const uint8_t data_ids_{s.snake}[16] = {{{ids}}};")
    lines += ["", "const dspkit_message_t dspkit_messages[DSPKIT_N_MESSAGES] = {"]
    for s in specs:
        lo = s.layout
        lines.append(
            f"    {{0x{lo.frame_id:03X}u, {lo.length}u, DSPKIT_NODE_{lo.sender}, "
            f"{lo.cycle_time_ms}u, {s.tick_bits}u, {s.counter_rule}, data_ids_{s.snake}}},"
            f"  /* {lo.name} */"
        )
    lines += ["};", "", "const char *const dspkit_reason_names[DSPKIT_N_REASONS] = {",
              '    "ok",']
    lines += [f'    "{r}",' for r in REJECTIONS]
    lines += [
        "};",
        "",
        "int dspkit_message_index(uint32_t frame_id)",
        "{",
        "    int i;",
        "    for (i = 0; i < DSPKIT_N_MESSAGES; i++) {",
        "        if (dspkit_messages[i].frame_id == frame_id) {",
        "            return i;",
        "        }",
        "    }",
        "    return -1;",
        "}",
        "",
        "uint8_t dspkit_p02_crc(const uint8_t *data, uint8_t length, const uint8_t *data_ids)",
        "{",
        "    uint8_t crc = DSPKIT_CRC8H2F_INIT;",
        "    uint8_t i;",
        "    for (i = 1u; i < length; i++) {   /* & 0xFF: also right where char is 16 bits */",
        "        crc = dspkit_crc8h2f_table[(crc ^ data[i]) & 0xFFu];",
        "    }",
        "    crc = dspkit_crc8h2f_table[(crc ^ data_ids[data[1] & 0x0Fu]) & 0xFFu];",
        "    return (uint8_t)((crc ^ DSPKIT_CRC8H2F_XOR_OUT) & 0xFFu);",
        "}",
        "",
    ]
    for s in specs:
        lines += _check_fn(s)
    lines += [
        "int dspkit_check(int idx, const uint8_t *data, dspkit_unpacked_t *out,",
        "                 uint32_t *tick_low, uint8_t *counter)",
        "{",
        "    switch (idx) {",
    ]
    for s in specs:
        lines.append(f"    case {s.macro}: return check_{s.snake}(data, out, tick_low, counter);")
    lines += [
        f"    default: return {reason_macro(errors.UnknownIdError.reason)};",
        "    }",
        "}",
        "",
        "int dspkit_encode(int idx, const dspkit_unpacked_t *in, uint8_t *data)",
        "{",
        "    int n;",
        "    switch (idx) {",
    ]
    for s in specs:
        lines.append(
            f"    case {s.macro}: n = {DB_NAME}_{s.snake}_pack(data, &in->{s.snake}, "
            f"{s.layout.length}u); break;"
        )
    lines += [
        "    default: return -1;",
        "    }",
        "    if (n < 0) {",
        "        return -1;",
        "    }",
        "    data[0] = dspkit_p02_crc(data, (uint8_t)n, dspkit_messages[idx].data_ids);",
        "    return n;",
        "}",
        "",
    ]
    lines += _fields_fns(specs)
    return "\n".join(lines)


def _fields_fns(specs: list[MessageSpec]) -> list[str]:
    get = ["int dspkit_fields_get(int idx, const dspkit_unpacked_t *m, int32_t *out)", "{",
           "    switch (idx) {"]
    put = ["int dspkit_fields_set(int idx, const int32_t *in, dspkit_unpacked_t *m)", "{",
           "    switch (idx) {"]
    for s in specs:
        get.append(f"    case {s.macro}:")
        put.append(f"    case {s.macro}:")
        for i, sig in enumerate(s.layout.signals):
            f = f"m->{s.snake}.{_field(sig)}"
            get.append(f"        out[{i}] = (int32_t){f};")
            ctype = _c_type(sig)
            put.append(f"        {f} = ({ctype})in[{i}];")
        get.append(f"        return {len(s.layout.signals)};")
        put.append(f"        return {len(s.layout.signals)};")
    for fn in (get, put):
        fn += ["    default:", "        return -1;", "    }", "}", ""]
    return get + put


def _c_type(sig: SignalLayout) -> str:
    """The integer type cantools gives a signal of this width and signedness."""
    width = next(w for w in (8, 16, 32, 64) if sig.length <= w)
    return f"{'int' if sig.is_signed else 'uint'}{width}_t"


__all__ = ["DB_NAME", "REJECTIONS", "MessageSpec", "header", "message_specs", "source"]
