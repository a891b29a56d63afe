"""CAN bus load from the frames a run actually sent, with worst-case bit stuffing.

Classic CAN, 11-bit identifier, DLC bytes of data: the longest a frame can be on the wire,
stuff bits included, plus the 3-bit interframe space, is

    bits(DLC) = 47 + 8·DLC + floor((34 + 8·DLC − 1) / 4)

(Davis, Burns, Bril, Lukkien, "Controller Area Network (CAN) schedulability analysis:
Refuted, revisited and revised", Real-Time Systems 35(3), 2007, Eq. 4 with g = 34 for
standard identifiers: C = (g + 8s + 13 + floor((g + 8s − 1)/4))·τ_bit). 34 of the 47 fixed
bits are exposed to stuffing (SOF to CRC), one stuff bit per 4 after the first 5.
An 8-byte frame is 135 bits: 135 µs at 1 Mbit/s.
"""

from __future__ import annotations

import re
from collections import Counter
from pathlib import Path
from typing import Any

# IDs the plant loop sends once per tick (PLANT_Angles, PLANT_Rates) or answers once per
# tick (DSP_TorqueCmd); the status frames are periodic in time (status_period_ms).
PER_TICK_IDS = (0x100, 0x200, 0x201)
_LINE = re.compile(r"^\(\s*[\d.]+\)\s+\S+\s+([0-9A-Fa-f]+)#(R?)([0-9A-Fa-f]*)")


def frame_bits(dlc: int) -> int:
    """Worst-case length of a classic 11-bit CAN data frame incl. interframe space, bits."""
    if not 0 <= dlc <= 8:
        raise ValueError(f"classic CAN DLC must be 0..8, got {dlc}")
    return 47 + 8 * dlc + (34 + 8 * dlc - 1) // 4


def count_frames(traffic_log: Path) -> dict[tuple[int, int], int]:
    """{(arbitration ID, DLC): count} from a candump -L log (python-can's .log writer)."""
    counts: Counter = Counter()
    with open(traffic_log, encoding="utf-8") as f:
        for line in f:
            m = _LINE.match(line)
            if not m:
                continue
            can_id = int(m.group(1), 16)
            dlc = len(m.group(3)) // 2
            counts[(can_id, dlc)] += 1
    return dict(counts)


def bus_load(traffic_log: Path, duration_s: float, ticks: int, rate_hz: float,
             bitrate: int = 1_000_000) -> dict[str, Any]:
    """Bus load of one run and the highest loop rate the bus allows.

    The loop's frames are split into per-tick frames (their bits per tick scale with the
    rate) and periodic frames (their bits per second do not); the bus saturates where
    ``rate · bits_per_tick + periodic_bits_per_s = bitrate``.
    """
    counts = count_frames(traffic_log)
    per_tick_bits = 0.0
    periodic_bits = 0
    by_id: dict[str, int] = {}
    for (can_id, dlc), n in counts.items():
        by_id[f"0x{can_id:03X}"] = by_id.get(f"0x{can_id:03X}", 0) + n
        if can_id in PER_TICK_IDS:
            per_tick_bits += n * frame_bits(dlc)
        else:
            periodic_bits += n * frame_bits(dlc)
    bits_per_tick = per_tick_bits / ticks if ticks else 0.0
    periodic_bits_per_s = periodic_bits / duration_s if duration_s else 0.0
    total_bits_per_s = (per_tick_bits + periodic_bits) / duration_s if duration_s else 0.0
    max_rate = ((bitrate - periodic_bits_per_s) / bits_per_tick) if bits_per_tick else None
    return {
        "what": "bits on a classic CAN bus for the frames in traffic.log, worst-case stuffing, "
                "incl. 3-bit interframe space: 47 + 8*DLC + floor((34 + 8*DLC - 1)/4) "
                "(Davis et al. 2007, Eq. 4)",
        "bitrate_bit_s": bitrate,
        "rate_hz": rate_hz,
        "duration_s": duration_s,
        "ticks": ticks,
        "frames_by_id": by_id,
        "frames_total": sum(counts.values()),
        "bits_per_tick": bits_per_tick,
        "periodic_bits_per_s": periodic_bits_per_s,
        "load_percent": 100.0 * total_bits_per_s / bitrate,
        "max_loop_rate_hz": max_rate,
    }
