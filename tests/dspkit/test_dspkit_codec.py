"""The C codec against the Python codec, bit for bit, on 10^5 random frames per message.

Both ways: C packs what Python decodes and Python packs what C decodes, judged against an
independent numpy packing from the DBC layouts (wire_frames.pack); corrupted frames, wrong
DLCs, unknown IDs and non-data frames are rejected by both with the same reason; through
the receiver, counter repeats and jumps (and the DSP's own frames) too, with the same
unwrapped ticks. Everything goes through C in one batched ctypes call per array.
"""

from __future__ import annotations

import can
import numpy as np
import pytest

import protocol
from hil.controllers import HoldReference
from hil.dspkit import native
from hil.dspkit.presets_c import tick_reference
from protocol.catalogue import layouts

from .wire_frames import pack, python_reason, random_raw, tick_consistent

N = 100_000
MESSAGES = list(layouts())


def frames_of(frame_id: int, data: np.ndarray, dlc: int = 8, flags: int = 0) -> np.ndarray:
    f = np.zeros(len(data), native.FRAME_DTYPE)
    f["id"], f["dlc"], f["flags"] = frame_id, dlc, flags
    f["data"] = data
    return f


def messages_of(frames: np.ndarray) -> list[can.Message]:
    out = []
    for f in frames:
        flags = int(f["flags"])
        out.append(can.Message(
            arbitration_id=int(f["id"]), data=bytes(f["data"][: int(f["dlc"])]),
            dlc=int(f["dlc"]), is_extended_id=bool(flags & native.FLAG_EXTENDED),
            is_remote_frame=bool(flags & native.FLAG_REMOTE),
            is_error_frame=bool(flags & native.FLAG_ERROR), check=False))
    return out


@pytest.mark.parametrize("name", MESSAGES)
def test_encode_both_ways_and_decode_both_ways(kit: native.Native, name: str) -> None:
    layout = layouts()[name]
    idx = MESSAGES.index(name)
    rng = np.random.default_rng(idx)
    raw = tick_consistent(layout, random_raw(layout, N, rng))
    want = pack(layout, raw)
    got = kit.encode(np.full(N, idx), raw)
    np.testing.assert_array_equal(got, want)  # C packs as the DBC says
    reasons, fields = kit.decode(frames_of(layout.frame_id, want))
    assert not reasons.any()
    raw[:, 0] = want[:, 0]  # the crc column: what was computed
    np.testing.assert_array_equal(fields, raw)  # C unpacks every signal
    # Python decodes what C packed, and packs it back to the same bytes
    for row in got[:: max(1, N // 20_000)]:
        msg = can.Message(arbitration_id=layout.frame_id, data=bytes(row), is_extended_id=False)
        again = protocol.encode(protocol.decode(msg))  # low tick bits re-encode as such
        assert bytes(again.data) == bytes(row)


@pytest.mark.parametrize("name", MESSAGES)
def test_every_python_encoding_decodes_in_c(kit: native.Native, name: str) -> None:
    """Python packs (protocol.encode of frames on the raw grid), C decodes to the raw values."""
    layout = layouts()[name]
    idx = MESSAGES.index(name)
    rng = np.random.default_rng(100 + idx)
    raw = tick_consistent(layout, random_raw(layout, N, rng))
    want = pack(layout, raw)
    py = np.zeros_like(want)
    for i, row in enumerate(want):
        msg = can.Message(arbitration_id=layout.frame_id, data=bytes(row), is_extended_id=False)
        py[i] = np.frombuffer(bytes(protocol.encode(protocol.decode(msg)).data), np.uint8)
    np.testing.assert_array_equal(py, want)
    reasons, fields = kit.decode(frames_of(layout.frame_id, py))
    assert not reasons.any()
    np.testing.assert_array_equal(fields[:, 1:], raw[:, 1:])


@pytest.mark.parametrize("name", MESSAGES)
def test_corrupted_frames_rejected_alike(kit: native.Native, name: str) -> None:
    layout = layouts()[name]
    idx = MESSAGES.index(name)
    rng = np.random.default_rng(200 + idx)
    raw = random_raw(layout, N, rng, in_range=False)  # also beyond the DBC ranges
    data = pack(layout, raw)
    kind = rng.integers(0, 6, N)
    flip = kind == 1  # one or more corrupted bytes, CRC left as it was
    pos = rng.integers(0, 8, N)
    data[flip, pos[flip]] ^= rng.integers(1, 256, flip.sum(), dtype=np.int64).astype(np.uint8)
    frames = frames_of(layout.frame_id, data)
    frames["dlc"][kind == 2] = rng.integers(0, 8, (kind == 2).sum())
    frames["id"][kind == 3] = rng.integers(0, 0x800, (kind == 3).sum())
    frames["flags"][kind == 4] = rng.choice([1, 2, 4], (kind == 4).sum())
    reasons, _ = kit.decode(frames)
    got = [native.REASONS[r] for r in reasons]
    want = [python_reason(m) for m in messages_of(frames)]
    mismatch = [(i, g, w) for i, (g, w) in enumerate(zip(got, want, strict=True)) if g != w]
    assert not mismatch, mismatch[:10]
    seen = set(want)
    assert {"ok", "bad_crc", "wrong_dlc", "remote_or_error_frame"} <= seen, seen


def test_receiver_stream_same_reasons_and_ticks(kit: native.Native) -> None:
    """One stream of every message with counter repeats, jumps, resyncs, tick wraps and
    frames of the DSP's own, through protocol.Receiver + DspSide's rule and the C node."""
    rng = np.random.default_rng(7)
    lay = [layouts()[n] for n in MESSAGES]
    n = 5 * N
    which = rng.integers(0, len(lay), n)
    step = rng.choice([0, 1, 1, 1, 1, 2, 3, 4, 9], n)  # tick advance: repeats, jumps
    tick = np.cumsum(step) + 60_000  # crosses the 16-bit wrap
    frames = np.zeros(n, native.FRAME_DTYPE)
    counters = np.zeros(len(lay), np.int64)
    for m, layout in enumerate(lay):
        sel = np.flatnonzero(which == m)
        raw = random_raw(layout, len(sel), rng)
        names = [s.name for s in layout.signals]
        k = tick[sel]
        if "tick" in names:
            raw[:, names.index("tick")] = k & layout.signal("tick").mask
        if "tick_echo" in names:
            raw[:, names.index("tick_echo")] = k & 0xFFFF
        if "tick_hi" in names:
            raw[:, names.index("tick_hi")] = (k >> 4) & 0xF
        if layout.name in ("PLANT_Angles", "PLANT_Rates"):
            raw[:, names.index("counter")] = k & 0xF
        else:  # +1 per frame, sometimes repeated or skipped
            inc = rng.choice([0, 1, 1, 1, 1, 1, 2, 5], len(sel))
            raw[:, names.index("counter")] = (counters[m] + np.cumsum(inc)) & 0xF
        frames[sel] = frames_of(layout.frame_id, pack(layout, raw))
    bad = rng.random(n) < 0.02
    frames["data"][bad, 3] ^= 0x40
    host = native.Host(kit, "bench", "pid", dt_s=1e-3, status_every_ticks=50,
                       reference=tick_reference(HoldReference(), 1e-3))
    results, ticks, _sent = host.rx_batch(frames)
    got = [native.REASONS[-r] if r < 0 else "ok" for r in results]
    rx = protocol.Receiver(max_delta_counter=3)  # the bench preset's
    want, want_ticks = [], []
    for msg in messages_of(frames):
        want.append(python_reason(msg, rx))
        want_ticks.append(-1 if rx.tick_ref is None else rx.tick_ref)
    mismatch = [(i, g, w) for i, (g, w) in enumerate(zip(got, want, strict=True)) if g != w]
    assert not mismatch, mismatch[:10]
    np.testing.assert_array_equal(ticks, np.array(want_ticks))
    assert {"ok", "counter_repeat", "counter_jump", "bad_crc", "wrong_sender"} <= set(want)
