"""The fast tier's share of test_batched_loop.py's whole-case comparison.

``test_batched_cases_equal_the_scalar_reference`` (slow tier) runs every controller on
each of four kinds of case, 16 cases both ways. Here each controller runs one of them, a
different kind each (step; road; road with every mismatch, noise scale and wire rounding;
a 500 Hz step with the preset mismatch and wire rounding), so every controller and every
kind of case is still compared in the fast tier, with the same tolerance.
"""

from __future__ import annotations

from hil.engine.runner import run_case_scalar, run_chunk
from tests.engine.test_loop import assert_rows_equal, cases_both_ways


def test_one_case_per_controller_equals_the_scalar_reference():
    cases = cases_both_ways()
    kinds = len(cases) // 4  # cases_both_ways: four kinds per controller, controller-major
    picked = [cases[c * kinds + c % kinds] for c in range(4)]
    assert len({c.controller for c in picked}) == 4
    assert len({(c.scenario, c.quantize_wire, c.rate_hz) for c in picked}) == 4
    assert_rows_equal(picked)


def test_the_batched_c_laws_are_within_1e6_rad_of_the_python_spec():
    """The campaign rows against the Python laws (the scalar engine, ``engine: scalar``):
    the error metrics are angles, so the host build's 1e-6 rad bound holds for them too, on
    every kind of case (wire rounding and 500 Hz included)."""
    cases = cases_both_ways()
    kinds = len(cases) // 4
    picked = [cases[c * kinds + (c + 1) % kinds] for c in range(4)]
    for case, row in zip(picked, run_chunk(picked)["rows"], strict=True):
        spec = run_case_scalar(case, dsp_impl="python")
        assert row["ended"] == spec["ended"] == "completed"
        for ax in ("az", "el"):
            for key in ("mean_abs_error_rad", "max_abs_error_rad"):
                assert abs(row[f"{ax}.{key}"] - spec[f"{ax}.{key}"]) <= 1e-6, (
                    case.label(), ax, key)
