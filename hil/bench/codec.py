"""µs per encode / decode, ours vs cantools: tools/bench_codec.py's ``measure_codec``."""

from __future__ import annotations

import importlib.util
from pathlib import Path
from typing import Any

TOOL = Path(__file__).resolve().parents[2] / "tools" / "bench_codec.py"


def measure(repeats: int = 7, number: int = 20_000) -> dict[str, Any]:
    spec = importlib.util.spec_from_file_location("bench_codec", TOOL)
    if spec is None or spec.loader is None:
        return {"error": f"{TOOL} not found"}
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    results = module.measure_codec(repeats, number)
    return {
        "what": "tools/bench_codec.py measure_codec: protocol.encode(frame) -> can.Message and "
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
