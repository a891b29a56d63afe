"""The batched closed loop reproduces the scalar one (``hil sim --dsp-impl c``'s) case by case.

Its pieces first: the wire's rounding on arrays equals hil.loop.wire bit for bit, the gyro
noise streams are plant.Plant's, the streamed metrics are hil.record.metrics'. Then whole
cases run both ways (:func:`run_chunk` batched, :func:`run_case_scalar` one by one with the
law's C port, ``hil sim --dsp-impl c``'s controller: the same plant parameters, the same
roads, the same noise seeds, the same C law) and agree within 1e-9 (the law is bit for bit
the scalar C controller's, tests/engine/test_kit_law.py; what differs is BatchPlant's vector
arithmetic and the streamed metrics). The C law against the Python spec: 1e-6 rad in
tests/dspkit/test_dspkit_host_double.py.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

from hil.campaign.sweep.cases import case_from_factors
from hil.config import scenarios
from hil.engine import wire as batched_wire
from hil.engine.metrics import AxisAccumulator
from hil.engine.noise import GyroNoise
from hil.engine.runner import METRICS, run_case_scalar, run_chunk
from hil.loop import wire
from hil.record.metrics import AxisMetrics
from hil.record.rows import INDEX
from hil.run import sim
from plant import Plant
from plant.params import BENCH, params_from_dict


def test_wire_rounding_on_arrays_is_the_scalar_wire_bit_for_bit():
    rng = np.random.default_rng(0)
    n = 4000
    q = np.concatenate([rng.uniform(-7.0, 7.0, n), [math.pi, -math.pi, math.pi - 1e-9,
                                                   -math.pi - 1e-12, 0.0, -0.0]])
    w = np.concatenate([rng.normal(0, 2.0, n), [2.7, -2.7, 2.621435, -2.62144, 0.0, 1e-9]])
    tau = np.concatenate([rng.normal(0, 5e4, n), [7e4, -7e4, 65000.0, -65000.0, 1.0, 3.0]])
    q1, q2, w1, w2 = batched_wire.through_wire(q, q[::-1].copy(), w, w[::-1].copy())
    t1, t2, clipped = batched_wire.command_through_wire(tau, tau[::-1].copy())
    for j in range(q.size):
        m = wire.through_wire(wire.WireMeasurement(j, float(q[j]), float(q[-1 - j]),
                                                   float(w[j]), float(w[-1 - j])))
        assert (q1[j], q2[j], w1[j], w2[j]) == (m.q_az_rad, m.q_el_rad, m.omega_az_rad_s,
                                                m.omega_el_rad_s), j
        (a1, a2), c = wire.command_through_wire((float(tau[j]), float(tau[-1 - j])))
        assert (t1[j], t2[j], bool(clipped[j])) == (a1, a2, c), j


@pytest.mark.parametrize("block", [2, 7, 512])
def test_gyro_noise_is_the_scalar_plants(block):
    only_az = params_from_dict({"sensors": {"el": {"gyro_noise_std_rad_s": 0.0}}})
    only_el = params_from_dict({"sensors": {"az": {"gyro_noise_std_rad_s": 0.0}}})
    ideal = params_from_dict({"sensors": {"az": {"gyro_noise_std_rad_s": 0.0},
                                          "el": {"gyro_noise_std_rad_s": 0.0}}})
    params = [BENCH, only_az, ideal, only_el, params_from_dict({"sensors": {"seed": 9}})]
    seeds = [3, 4, 5, 6, 3]
    noise = GyroNoise(params, seeds, block_ticks=block)
    plants = [Plant(p, seed=s) for p, s in zip(params, seeds, strict=True)]
    for k in range(40):
        n_az, n_el = noise.at(k)
        for j, p in enumerate(plants):
            m, tr = p.measure(), p.truth()
            # the measurement is (q̇ + ḣ) + noise: subtracting the truth leaves the noise
            assert_allclose([m.omega_az_rad_s - tr.omega_az_rad_s,
                             m.omega_el_rad_s - tr.omega_el_rad_s], [n_az[j], n_el[j]],
                            rtol=0, atol=1e-18)
            p.step(1e3 * math.sin(k), 0.0)


def axis_metrics(t, theta, ref, tau, cmd, window, step_time_s, step_rad):
    """hil.record.metrics' figures of one axis (what summary.json reports), from the rows
    a recording of these signals would have."""
    m = AxisMetrics("az", window, step_time_s, step_rad, None)
    row = [0.0] * len(INDEX)
    for k in range(t.size):
        row[m.i_theta] = theta[k]
        row[m.i_err] = ref[k] - theta[k]
        row[m.i_tau] = tau[k]
        row[m.i_cmd] = cmd[k]
        m.add(row, float(t[k]))
    return m.result(t.size)


def test_streamed_metrics_are_the_recorded_ones():
    rng = np.random.default_rng(4)
    n, dt = 6, 1e-3
    t = np.arange(3000) * dt
    step = 0.2
    theta = step * (1.0 - np.exp(-np.clip(t - 2.0, 0, None)[:, None] / rng.uniform(
        0.05, 0.5, (1, n))) * np.cos(9.0 * np.clip(t - 2.0, 0, None))[:, None])
    theta[t < 2.0] = 0.0
    theta[:, 3] = step * (t >= 2.0)  # settles at once
    theta[:, 4] = 0.0  # never moves: never settles
    theta[2500, 5] = np.nan  # diverged
    tau = rng.normal(0, 1e4, (t.size, n))
    cmd = rng.normal(0, 1e4, (t.size, n))
    ref = step * (t >= 2.0)
    for window, st, sr in (((1.8, 2.9), 2.0, step), ((0.5, 2.5), None, None)):
        acc = AxisAccumulator(n, dt, window, st, sr)
        r = ref if st is not None else np.zeros_like(t)
        for k in range(t.size):
            acc.add(k, r[k] - theta[k], tau[k], cmd[k])
        got = acc.result()
        for j in range(n):
            want = axis_metrics(t, theta[:, j], r, tau[:, j], cmd[:, j], window, st, sr)
            for key, v in want.items():
                g = got[key][j]
                if v is None or g is None or isinstance(v, bool):
                    assert g == v, (key, j)
                else:
                    assert_allclose(g, v, rtol=1e-12, err_msg=f"{key} run {j}")


def cases_both_ways():
    """Every controller, step and road, mismatch, noise scale and wire rounding."""
    out = []
    for ctrl in ("pid", "smc", "smc_rbf", "smc_rbf_paper"):
        for i, extra in enumerate((
                {"scenario": "step"},
                {"scenario": "road", "road_class": "E", "speed_kmh": 30.0, "seed": 4},
                {"scenario": "road", "road_class": "D", "speed_kmh": 20.0, "seed": 2,
                 "mismatch.inertia": 1.2, "mismatch.friction": 1.5,
                 "mismatch.unbalance": 2.0, "mismatch.lag": 1.3, "mismatch.gyro_bias": 3.0,
                 "gyro_noise_scale": 3.0, "quantize_wire": True},
                {"scenario": "step", "quantize_wire": True, "rate_hz": 500.0,
                 "mismatch": "inertia=1.3,friction=2,unbalance=3"})):
            out.append({"controller": ctrl, "duration_s": 3.0, **extra,
                        "seed": extra.get("seed", i)})
    return [case_from_factors(i, f) for i, f in enumerate(out)]


def test_batched_cases_equal_the_scalar_reference():
    cases = cases_both_ways()
    assert_rows_equal(cases)
    assert all(r["ended"] == "completed" for r in run_chunk(cases)["rows"])


@pytest.mark.parametrize("impl", ["python", "c"])
def test_the_scalar_reference_is_hil_sim(impl):
    case = case_from_factors(0, {"controller": "smc_rbf", "scenario": "road",
                                 "road_class": "E", "speed_kmh": 30.0, "seed": 3,
                                 "duration_s": 2.0})
    preset = case.run_preset()
    scenario = scenarios.build(case.scenario_spec(), preset.dt_s)
    res = sim.run_offline(preset, scenario, "smc_rbf", None, seed=3, dsp_impl=impl)
    row = run_case_scalar(case, dsp_impl=impl)
    for ax in ("az", "el"):
        for key, v in res.summary["metrics"][ax].items():
            assert row[f"{ax}.{key}"] == v


def assert_rows_equal(cases):
    """Each case's row batched (one chunk) equals its scalar row with the same C law
    (hil sim --dsp-impl c's) within 1e-9."""
    for case, row in zip(cases, run_chunk(cases)["rows"], strict=True):
        ref = run_case_scalar(case, dsp_impl="c")
        assert row["case"] == ref["case"] == case.key
        for key in METRICS:
            a, b = row[key], ref[key]
            if isinstance(b, float) and a is not None:
                assert_allclose(a, b, rtol=1e-9, atol=1e-12, err_msg=f"{case.label()}: {key}")
            else:
                assert a == b, f"{case.label()}: {key}: {a!r} != {b!r}"


def test_a_replayed_hull_motion_both_ways():
    csv = str(Path(__file__).resolve().parents[2] / "configs/excitation/road_E_30kmh.csv")
    assert_rows_equal([case_from_factors(i, {
        "controller": c, "scenario": "replay", "excitation": csv, "excitation_scale": 1.5,
        "duration_s": 1.0, "seed": i}) for i, c in enumerate(("smc", "pid"))])


def test_a_failing_controller_goes_to_safe_state_both_ways(tmp_path):
    # the paper's plant (no actuator limits) and a learning rate of 1e38 (about the most the
    # kit's float build holds): the weights and the torque explode, the law returns NaN
    preset = tmp_path / "explode.yaml"
    preset.write_text("plant_base: paper\ncontrollers:\n  smc_rbf_paper: {switching: sgn, "
                      "Gamma: [1.0e-38, 1.0e-38]}\n", encoding="utf-8")
    cases = [case_from_factors(0, {"controller": "smc_rbf_paper", "preset": str(preset),
                                   "duration_s": 3.0}),
             case_from_factors(1, {"controller": "smc_rbf_paper", "duration_s": 3.0})]
    assert_rows_equal(cases)
    rows = run_chunk(cases)["rows"]  # the campaign goes on: the chunk's other case completes
    assert [r["ended"] for r in rows] == ["controller_failed", "completed"]
    assert [r["safe_state_entries"] for r in rows] == [1, 0]
