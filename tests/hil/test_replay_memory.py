"""A replay built from a long file reads what its run needs (issue 26, item 1): the
scenario's excitation stops past the run's end, a run past the file is still refused, the
rebasing to 0 is recorded (contract 2: excitation.rebased_by_rad), and the memory does not
follow the file's length."""

from __future__ import annotations

import tracemalloc

import pytest
from numpy.testing import assert_allclose

from hil.config import scenarios
from hil.errors import ConfigError
from plant.excitation import read_hull_motion
from plant.excitation_csv import MARGIN_S
from plant.plant import HullSampler
from tests.plant.test_plant_excitation_streaming import _file, _sine_motion


def test_a_replay_reads_only_its_duration_and_still_refuses_a_run_past_the_file(tmp_path):
    p = _file(tmp_path, 60.0)
    sc = scenarios.build(scenarios.ScenarioSpec("replay", excitation_path=str(p),
                                                duration_s=3.0), 1e-3)
    assert not sc.excitation_source["whole_file"]
    assert sc.excitation.t_s[-1] < 3.0 + MARGIN_S + 0.01
    whole = scenarios.build(scenarios.ScenarioSpec("replay", excitation_path=str(p)), 1e-3)
    assert whole.duration_s == pytest.approx(60.0) and whole.excitation_source["whole_file"]
    with pytest.raises(ConfigError, match="the file lasts 60 s, the run 61 s"):
        scenarios.build(scenarios.ScenarioSpec("replay", excitation_path=str(p),
                                               duration_s=61.0), 1e-3)
    held = scenarios.build(scenarios.ScenarioSpec("replay", excitation_path=str(p),
                                                  duration_s=61.0, excitation_hold=True), 1e-3)
    assert held.excitation.t_s[-1] >= 61.0


def test_the_rebasing_is_recorded_as_what_was_subtracted(tmp_path):
    p = _file(tmp_path, 5.0)
    m = _sine_motion(5.0, 200.0)
    sc = scenarios.build(scenarios.ScenarioSpec("replay", excitation_path=str(p),
                                                duration_s=2.0, excitation_scale=0.5), 1e-3)
    off = sc.excitation_source["rebased_by_rad"]
    assert off == pytest.approx({"yaw": 0.5 * m.yaw_rad[0], "pitch": 0.5 * m.pitch_rad[0]},
                                abs=1e-9)
    assert sc.excitation.pitch_rad[0] == 0.0
    raw = read_hull_motion(p, 1e-3, 0.5, until_s=2.0).motion
    assert_allclose(sc.excitation.pitch_rad + off["pitch"], raw.pitch_rad, atol=1e-15)


def test_memory_of_a_replay_does_not_follow_the_files_length(tmp_path):
    """Python allocations (tracemalloc) while building a 2 s replay of a 6 s and of a
    60 s file: within 1.3x (the whole-file reader held the text, a list per row and the
    columns: ~10x here)."""
    short, long = _file(tmp_path, 6.0, 1000.0, "short.csv"), _file(tmp_path, 60.0, 1000.0,
                                                                    "long.csv")
    peaks = {}
    for name, path in (("warm", short), ("short", short), ("long", long)):
        tracemalloc.start()
        sc = scenarios.build(scenarios.ScenarioSpec("replay", excitation_path=str(path),
                                                    duration_s=2.0), 1e-3)
        HullSampler(sc.excitation).at(1.0)
        peaks[name] = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        del sc
    assert peaks["long"] <= 1.3 * peaks["short"], peaks
