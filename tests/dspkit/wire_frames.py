"""Random frames of every message, packed in numpy from the DBC layouts (a third,
independent packing to judge the C and Python codecs against)."""

from __future__ import annotations

import numpy as np

import protocol
from protocol import e2e
from protocol.catalogue import MessageLayout, layouts

TABLE = np.array(e2e.TABLE, np.uint8)
SENDER_DSP = {name for name, lo in layouts().items() if lo.sender == "DSP"}


def random_raw(layout: MessageLayout, n: int, rng: np.random.Generator,
               in_range: bool = True) -> np.ndarray:
    """(n, 8) int32 raw signals in DBC order: in the DBC range, or anywhere in the bits."""
    out = np.zeros((n, 8), np.int32)
    for i, sig in enumerate(layout.signals):
        lo, hi = (sig.raw_min, sig.raw_max) if in_range else (sig.width_min, sig.width_max)
        out[:, i] = rng.integers(lo, hi + 1, n, dtype=np.int64)
    return out


def tick_consistent(layout: MessageLayout, raw: np.ndarray) -> np.ndarray:
    """PLANT_Rates: the counter must be the tick's low nibble (make it so)."""
    names = [s.name for s in layout.signals]
    if layout.name == "PLANT_Rates":
        raw[:, names.index("counter")] = raw[:, names.index("tick")] & 0xF
    return raw


def pack(layout: MessageLayout, raw: np.ndarray) -> np.ndarray:
    """(n, 8) uint8 payloads with the E2E P02 CRC, from raw signals (crc column ignored)."""
    v = np.zeros(len(raw), np.uint64)
    for i, sig in enumerate(layout.signals):
        if sig.name == "crc":
            continue
        bits = raw[:, i].astype(np.int64) & sig.mask
        v |= bits.astype(np.uint64) << np.uint64(sig.start_bit)
    data = np.zeros((len(raw), 8), np.uint8)
    for b in range(8):
        data[:, b] = ((v >> np.uint64(8 * b)) & np.uint64(0xFF)).astype(np.uint8)
    data[:, 0] = crc(layout, data)
    return data


def crc(layout: MessageLayout, data: np.ndarray) -> np.ndarray:
    c = np.full(len(data), e2e.CRC8H2F_INIT, np.uint8)
    for b in range(1, layout.length):
        c = TABLE[c ^ data[:, b]]
    ids = np.array(layout.data_ids, np.uint8)[data[:, 1] & 0xF]
    return TABLE[c ^ ids] ^ np.uint8(e2e.CRC8H2F_XOR_OUT)


def python_reason(msg: object, receiver: protocol.Receiver | None = None) -> str:
    """What the Python side does with a frame: "ok" or the reason (DspSide's wrong_sender
    for a DSP frame on the DSP's input, when a receiver is given)."""
    try:
        frame = receiver.accept(msg) if receiver is not None else protocol.decode(msg)
    except protocol.ProtocolError as exc:
        return exc.reason
    if receiver is not None and protocol.message_name(frame) in SENDER_DSP:
        return "wrong_sender"
    return "ok"
