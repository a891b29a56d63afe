"""tools/tune.py evaluates a generation through hil sweep's executors: same result anywhere."""

from __future__ import annotations

from hil.engine.executors import LocalExecutor
from tests.hil.test_tuning import tune  # tools/tune.py, loaded by path as the tuner's tests do


def test_a_local_pool_gives_the_in_process_result():
    cs = tune.CostSettings(step_duration_s=2.2, road_duration_s=0.2, road_window_s=(0.0, 0.2))
    here = tune.tune("smc_rbf", maxiter=1, pop_per_dim=1, seed=3, cs=cs)
    with LocalExecutor(2) as ex:
        pool = tune.tune("smc_rbf", maxiter=1, pop_per_dim=1, seed=3, cs=cs, executor=ex)
    dims = len(tune.SPACES["smc_rbf"])
    assert here["nfev"] == pool["nfev"] == 2 * dims  # the first population and one more
    assert here["x_log10"] == pool["x_log10"] and here["cost"] == pool["cost"]
