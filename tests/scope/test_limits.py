"""The torque limits the scope draws come from the run's preset, or are not drawn."""

from __future__ import annotations

from pathlib import Path

import yaml

from hil.scope.limits import torque_limits_nm

PRESETS = Path(__file__).resolve().parents[2] / "configs" / "presets"


def test_limits_are_the_controllers_tau_max_in_the_preset_file():
    data = yaml.safe_load((PRESETS / "bench.yaml").read_text())
    for name in ("smc_rbf", "pid"):
        expected = tuple(float(v) for v in data["controllers"][name]["tau_max_nm"])
        assert torque_limits_nm({"preset": "bench", "controller": name}) == expected


def test_no_limits_rather_than_wrong_ones():
    assert torque_limits_nm({}) is None  # no summary yet
    assert torque_limits_nm({"preset": "no-such-preset", "controller": "pid"}) is None
    assert torque_limits_nm({"preset": "bench", "controller": "mymod:MyLaw"}) is None
