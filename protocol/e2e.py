"""AUTOSAR E2E Profile 2: CRC-8H2F and the data-ID rule.

Profile 2 (AUTOSAR E2E protocol specification, E2E_P02): byte 0 holds the CRC, the low
nibble of byte 1 the 4-bit alive counter. The CRC is CRC-8H2F (polynomial 0x2F, initial
value 0xFF, final XOR 0xFF, not reflected) over bytes 1..N-1 followed by one data-ID byte,
the data ID being ``DataIDList[counter]`` (16 values per message). This is the computation of
``cantools.autosar.end_to_end.compute_profile2_crc``; the tests check the two agree.
"""

from __future__ import annotations

from collections.abc import Sequence

CRC8H2F_POLY = 0x2F
CRC8H2F_INIT = 0xFF
CRC8H2F_XOR_OUT = 0xFF
#: The published check value: CRC-8H2F("123456789").
CRC8H2F_CHECK = 0xDF


def _make_table() -> tuple[int, ...]:
    table = []
    for byte in range(256):
        crc = byte
        for _ in range(8):
            crc = ((crc << 1) ^ CRC8H2F_POLY) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
        table.append(crc)
    return tuple(table)


#: CRC-8H2F byte table: ``crc = TABLE[crc ^ byte]`` per byte.
TABLE = _make_table()


def _make_table16() -> tuple[int, ...]:
    # Two bytes per lookup, indexed by a little-endian 16-bit word XOR the running CRC:
    # TABLE16[(b0 | b1 << 8) ^ crc] == TABLE[TABLE[crc ^ b0] ^ b1]. Used by the fast codec.
    return tuple(TABLE[TABLE[word & 0xFF] ^ (word >> 8)] for word in range(1 << 16))


TABLE16 = _make_table16()


def crc8h2f(data: bytes | bytearray, crc: int = CRC8H2F_INIT) -> int:
    """CRC-8H2F of ``data`` (reference implementation, one byte at a time)."""
    for byte in data:
        crc = TABLE[crc ^ byte]
    return crc ^ CRC8H2F_XOR_OUT


def profile2_crc(payload: bytes | bytearray, data_id_list: Sequence[int]) -> int:
    """The Profile 2 CRC of ``payload`` (byte 0, the CRC itself, is ignored).

    Parameters
    ----------
    payload : the whole frame payload, at least 2 bytes; the counter is ``payload[1] & 0xF``.
    data_id_list : the message's 16 data IDs, indexed by the counter.
    """
    if len(payload) < 2:
        raise ValueError("E2E Profile 2 needs at least 2 bytes")
    data_id = data_id_list[payload[1] & 0x0F]
    return crc8h2f(bytes(payload[1:]) + bytes([data_id]))


#: Profile 2's alive counter is 4 bits: it counts 0..15 and wraps.
COUNTER_MODULO = 16


def next_counter(counter: int) -> int:
    """The alive counter of the next frame a sender puts on the wire (wraps 15 -> 0)."""
    return (counter + 1) % COUNTER_MODULO


def parse_data_id_list(text: str) -> tuple[int, ...]:
    """The DBC attribute ``E2E_DataIDList`` ("0x10,0x11,...") as 16 ints in 0..255."""
    values = tuple(int(item.strip(), 0) for item in text.split(","))
    if len(values) != 16 or not all(0 <= v <= 0xFF for v in values):
        raise ValueError(f"E2E_DataIDList must hold 16 byte values, got {text!r}")
    return values


__all__ = [
    "COUNTER_MODULO",
    "CRC8H2F_CHECK",
    "next_counter",
    "TABLE",
    "TABLE16",
    "crc8h2f",
    "parse_data_id_list",
    "profile2_crc",
]
