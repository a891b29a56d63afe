"""protocol/README.md's frame table matches the DBC; the benchmark is callable."""

from __future__ import annotations

import importlib.util
from pathlib import Path
from types import ModuleType

ROOT = Path(__file__).resolve().parents[2]


def _load(name: str) -> ModuleType:
    spec = importlib.util.spec_from_file_location(name, ROOT / "tools" / f"{name}.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_readme_frame_table_is_generated_from_the_dbc() -> None:
    gen = _load("gen_frame_table")
    text = (ROOT / "protocol" / "README.md").read_text(encoding="utf-8")
    assert gen.splice(text, gen.render_table()) == text, (
        "protocol/README.md drifted from the DBC: run python tools/gen_frame_table.py"
    )
    assert gen.main(["--check"]) == 0


def test_measure_codec_returns_figures_per_message() -> None:
    bench = _load("bench_codec")
    results = bench.measure_codec(repeats=1, number=10)
    assert set(results) == {*bench.SAMPLE_FRAMES, "max"}
    for figures in results.values():
        assert set(figures) == {
            "ours_encode_us", "ours_decode_us", "cantools_encode_us", "cantools_decode_us"
        }
        assert all(value > 0 for value in figures.values())
