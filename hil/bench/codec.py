"""Microseconds per encode / decode of one frame: protocol's codec vs cantools.

Ours is measured whole: ``protocol.encode(frame)`` including the ``can.Message`` it
returns, and ``protocol.decode(msg)`` including the frame dataclass. cantools is its bare
``Message.encode(dict)`` / ``Message.decode(bytes)`` (no CRC, no can.Message, no frame), so
the comparison flatters cantools. Figures are medians over ``repeats`` timing runs.

Usage: python tools/bench_codec.py [--repeats 7] [--number 20000] (or
``python -m hil.bench.codec``); :func:`measure` is the ``codec`` section of ``hil bench``.
"""

from __future__ import annotations

import argparse
import statistics
import timeit
from typing import Any

import protocol

SAMPLE_FRAMES: dict[str, protocol.Frame] = {
    "DSP_TorqueCmd": protocol.TorqueCommand(54321, protocol.Mode.ENABLE, 12345.0, -2222.0, 7),
    "PLANT_Angles": protocol.MeasurementAngles(54321, 1.2345678, -0.0123456),
    "PLANT_Rates": protocol.MeasurementRates(54321, 0.4321, -1.2345),
    "PLANT_Status": protocol.Status(
        protocol.Node.PLANT, protocol.State.RUNNING, protocol.FaultFlags.TORQUE_SATURATED, 54321, 3
    ),
    "DSP_Status": protocol.Status(
        protocol.Node.DSP, protocol.State.RUNNING, protocol.FaultFlags.NONE, 54320, 9
    ),
}


def _median_us(stmt: Any, number: int, repeats: int) -> float:
    runs = timeit.repeat(stmt, number=number, repeat=repeats)
    return statistics.median(runs) / number * 1e6


def measure_codec(repeats: int = 7, number: int = 20_000) -> dict[str, dict[str, float]]:
    """Median µs per call, per message: ``{name: {ours_encode_us, ours_decode_us,
    cantools_encode_us, cantools_decode_us}}`` plus ``"max"`` over the messages."""
    db = protocol.database()
    results: dict[str, dict[str, float]] = {}
    for name, frame in SAMPLE_FRAMES.items():
        msg = protocol.encode(frame)
        ct_msg = db.get_message_by_name(name)
        payload = bytes(msg.data)
        signals = ct_msg.decode(payload, decode_choices=False)
        results[name] = {
            "ours_encode_us": _median_us(lambda f=frame: protocol.encode(f), number, repeats),
            "ours_decode_us": _median_us(lambda m=msg: protocol.decode(m), number, repeats),
            "cantools_encode_us": _median_us(
                lambda c=ct_msg, s=signals: c.encode(s), number, repeats
            ),
            "cantools_decode_us": _median_us(
                lambda c=ct_msg, p=payload: c.decode(p, decode_choices=False), number, repeats
            ),
        }
    keys = next(iter(results.values())).keys()
    results["max"] = {key: max(r[key] for r in results.values()) for key in keys}
    return results


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--number", type=int, default=20_000)
    args = parser.parse_args(argv)
    results = measure_codec(args.repeats, args.number)
    header = ("message", "ours enc", "ours dec", "cantools enc", "cantools dec")
    print(f"{header[0]:<14} {header[1]:>9} {header[2]:>9} {header[3]:>13} {header[4]:>13}")
    for name, r in results.items():
        print(
            f"{name:<14} {r['ours_encode_us']:>8.3f}  {r['ours_decode_us']:>8.3f}  "
            f"{r['cantools_encode_us']:>12.3f}  {r['cantools_decode_us']:>12.3f}   µs"
        )
    return 0


def measure(repeats: int = 7, number: int = 20_000) -> dict[str, Any]:
    results = measure_codec(repeats, number)
    return {
        "what": "hil.bench.codec measure_codec: protocol.encode(frame) -> can.Message and "
                "protocol.decode(msg) -> frame (with E2E CRC) vs cantools Message.encode(dict) / "
                f"decode(bytes) (no CRC, no can.Message); median of {repeats} x {number} calls",
        "repeats": repeats,
        "number": number,
        "per_message_us": results,
        "encode_ratio_cantools_over_ours": results["max"]["cantools_encode_us"]
        / results["max"]["ours_encode_us"],
        "decode_ratio_cantools_over_ours": results["max"]["cantools_decode_us"]
        / results["max"]["ours_decode_us"],
    }


if __name__ == "__main__":
    raise SystemExit(main())
