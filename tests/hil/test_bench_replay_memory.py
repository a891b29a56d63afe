"""The benchmark's replay-memory entry runs (small sizes; its ratio is a benchmark figure,
BENCHMARKS.md section 8, never asserted here)."""

from __future__ import annotations

import pytest

from hil.bench import markdown, replay_memory
from plant.excitation import read_hull_motion


def test_the_generated_file_passes_every_check_and_is_what_it_says(tmp_path):
    p = tmp_path / "sines.csv"
    size = replay_memory.write_sine_file(p, 3.0, 1000.0)
    assert size == p.stat().st_size
    got = read_hull_motion(p, 1e-3)
    assert got.source["rows"] == 3001 and got.source["file_duration_s"] == pytest.approx(3.0)
    assert got.notes == ()  # nothing resampled, shifted or ignored


def test_the_replay_memory_entry_runs_each_file_in_its_own_process(tmp_path):
    r = replay_memory.replay_rss(tmp_path, 0.2, 1.0, 3.0, 1000.0)
    for name, file_s in (("short", 1.0), ("long", 3.0)):
        run = r[name]
        assert run["exit_code"] == 0 and run["max_rss_kib"] > 0, run
        assert run["file_s"] == file_s and run["file_bytes"] > 0
        assert not (tmp_path / f"memory-replay-{name}.csv").exists()  # deleted after
        assert (tmp_path / f"memory-replay-{name}" / "summary.json").exists()
    assert r["ratio_long_over_short"] == pytest.approx(
        r["long"]["max_rss_kib"] / r["short"]["max_rss_kib"])
    text = "\n".join(replay_memory.render(r))
    assert "Replay of a long file" in text and f"{r['short']['max_rss_kib']} KiB" in text
    # and it is part of the memory section's markdown
    sim = {k: {"duration_s": 1.0, "max_rss_kib": 1, "wall_s": 1.0, "exit_code": 0}
           for k in ("short", "long")}
    section = {"what": "w", "sim": {**sim, "ratio_long_over_short": 1.0, "target_ratio": 1.2,
                                    "target_met": True},
               "loop": {"duration_s": 1.0, "max_rss_kib": 1, "wall_s": 1.0, "exit_code": 0},
               "formats": [], "replay": r}
    assert "Replay of a long file" in "\n".join(markdown._memory(section))
