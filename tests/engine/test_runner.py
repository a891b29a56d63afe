"""A case's result depends on the case alone: not on its chunk, its batch or its place.

That is what lets any executor split a campaign any way (and ``--resume`` split what is
left differently) and still write the same result file.
"""

from __future__ import annotations

import pytest

from hil.campaign.sweep.cases import case_from_factors
from hil.engine.runner import group_key, run_chunk


def make(i: int, **f):
    base = {"controller": "smc_rbf", "scenario": "road", "road_class": "E", "speed_kmh": 30.0,
            "duration_s": 0.4, "seed": i}
    return case_from_factors(i, {**base, **f})


@pytest.mark.parametrize("kernel", ["auto", "numpy"])
@pytest.mark.parametrize("controller", ["smc_rbf", "smc_rbf_paper", "smc", "pid"])
def test_a_case_gives_the_same_row_in_any_chunk(controller, kernel):
    probe = make(7, controller=controller, **{"mismatch.inertia": 1.1})
    others = [make(i, controller=controller) for i in range(5)] + [
        make(9, controller=controller, road_class="D", speed_kmh=20.0),
        make(10, controller=controller, **{"mismatch.friction": 0.5}),
        make(11, controller="pid" if controller != "pid" else "smc")]
    alone = run_chunk([probe], kernel=kernel)["rows"][0]
    first = run_chunk([probe] + others, kernel=kernel)["rows"][0]
    middle = run_chunk(others[:3] + [probe] + others[3:], kernel=kernel)["rows"][3]
    last = run_chunk(others + [probe], kernel=kernel)["rows"][-1]
    assert alone == first == middle == last  # bit for bit: floats compared with ==


def test_groups_split_by_what_a_batch_must_share():
    a, b = make(0), make(1, road_class="D", seed=5, **{"mismatch.lag": 2.0})
    assert group_key(a) == group_key(b)  # roads and plants may differ within a batch
    for other in (make(2, controller="pid"), make(3, duration_s=0.5),
                  make(4, quantize_wire=True), make(5, rate_hz=500.0)):
        assert group_key(other) != group_key(a)


def test_the_key_names_every_factor_and_not_the_index():
    a = make(0)
    assert make(0).key == a.key
    assert case_from_factors(99, {**{k: v for k, v in a.factors().items()}}).key == a.key
    assert make(0, **{"mismatch.gyro_bias": 1.5}).key != a.key
    assert make(0, mismatch="friction=2").key != a.key
    assert make(1).key != a.key  # seed 1
