"""Microseconds per encode / decode of one frame, protocol's codec vs cantools.

    python tools/bench_codec.py [--repeats 7] [--number 20000]

The benchmark is hil/bench/codec.py (also the ``codec`` section of ``hil bench``).
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from hil.bench.codec import SAMPLE_FRAMES, main, measure_codec  # noqa: E402

__all__ = ["SAMPLE_FRAMES", "main", "measure_codec"]

if __name__ == "__main__":
    raise SystemExit(main())
