"""tools/tune.py evaluates a generation through hil sweep's executors: same result anywhere."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

from hil.campaign.sweep.executors import LocalExecutor

REPO = Path(__file__).resolve().parents[2]


def load_tune():
    spec = importlib.util.spec_from_file_location("tune", REPO / "tools" / "tune.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules["tune"] = mod
    spec.loader.exec_module(mod)
    return mod


def test_a_local_pool_gives_the_in_process_result():
    tune = load_tune()
    cs = tune.CostSettings(step_duration_s=2.2, road_duration_s=0.2, road_window_s=(0.0, 0.2))
    here = tune.tune("smc", maxiter=1, popsize=5, seed=3, cs=cs)
    with LocalExecutor(2) as ex:
        pool = tune.tune("smc", maxiter=1, popsize=5, seed=3, cs=cs, executor=ex)
    assert here["nfev"] == pool["nfev"] == 10
    assert here["x_log10"] == pool["x_log10"] and here["cost"] == pool["cost"]
