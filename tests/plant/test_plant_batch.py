"""BatchPlant (numpy arrays) equals N scalar Plants (floats), parameters differing per plant."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose
from plant_helpers import sine_pitch

from plant import BENCH, PAPER, Plant, params_from_dict
from plant.batch import BatchPlant, HullMotionBatch, road_hull_motions, spread_params
from plant.road import hull_motion

KERNELS = ["numpy", "c", "c-scalar"]


@pytest.mark.parametrize("kernel", KERNELS)
@pytest.mark.parametrize("per_plant", [False, True], ids=["shared-hull", "own-hull"])
@pytest.mark.parametrize("base", [BENCH, PAPER, params_from_dict(
    {"actuator": {"az": {"backlash": {"enabled": True}}}})], ids=["bench", "paper", "backlash"])
def test_batch_equals_scalar_plants(base, per_plant, kernel):
    n, dt = 6, 1e-3
    plist = spread_params(base, n, rel=0.3, seed=11)
    assert len({p.body.m2_kg for p in plist}) == n
    if per_plant:  # each member on its own hull motion (one shorter: held beyond its end)
        hulls = [sine_pitch(0.02 * (1 + 0.3 * j), 0.7 + 0.2 * j, 0.45 if j == 2 else 1.0, dt,
                            yaw_amp_rad=0.01 * (j - 2), accel_z_amp=1.5 - 0.4 * j)
                 for j in range(n)]
        batch = BatchPlant(plist, dt_s=dt, excitation=hulls, kernel=kernel)
    else:
        hulls = [sine_pitch(0.02, 1.1, 1.0, dt, yaw_amp_rad=0.01, accel_z_amp=1.5)] * n
        batch = BatchPlant(plist, dt_s=dt, excitation=hulls[0], kernel=kernel)
    plants = [Plant(p, dt_s=dt, excitation=hl) for p, hl in zip(plist, hulls, strict=True)]
    rng = np.random.default_rng(0)
    for i in range(600):
        # commands large enough to saturate sometimes and to reach the end stops
        t1 = rng.normal(0, 3e4, n) + 6e4 * (i > 400)
        t2 = rng.normal(0, 2e4, n) - 5e4 * (i > 300)
        batch.step(t1, t2)
        for j, p in enumerate(plants):
            p.step(float(t1[j]), float(t2[j]))
    bt = batch.truth()
    for j, p in enumerate(plants):
        tr = p.truth()
        for name in ("q_az_rad", "q_el_rad", "dq_az_rad_s", "dq_el_rad_s", "theta_az_rad",
                     "theta_el_rad", "omega_az_rad_s", "omega_el_rad_s", "tau_az_nm",
                     "tau_el_nm", "motor_az_rad"):
            assert_allclose(getattr(bt, name)[j], getattr(tr, name), rtol=1e-9, atol=1e-9,
                            err_msg=name)
            if kernel == "c-scalar":  # the same operations on the same libm as math's
                assert getattr(bt, name)[j] == getattr(tr, name), name
        assert bt.saturated_az[j] == tr.saturated_az and bt.at_end_stop[j] == tr.at_end_stop
        assert batch.saturations_az[j] == p.saturations_az
        assert batch.saturations_el[j] == p.saturations_el
        assert batch.end_stop_hits[j] == p.end_stop_hits
    if base is not PAPER:
        assert batch.saturations_az.sum() > 0
    m = batch.measure()
    assert m.tick == 600 and m.q_az_rad.shape == (n,)


def test_batch_rejects_mixed_structure():
    with pytest.raises(ValueError, match="same model structure"):
        BatchPlant([BENCH, PAPER])


def test_batch_gyro_statistics():
    p = params_from_dict({"sensors": {"az": {"gyro_noise_std_rad_s": 1e-3,
                                             "gyro_bias_rad_s": 3e-4}}}, base=PAPER)
    batch = BatchPlant(p, n=5000, seed=1)
    m = batch.measure()
    assert_allclose(m.omega_az_rad_s.mean(), 3e-4, atol=4e-3 / math.sqrt(5000))
    assert_allclose(m.omega_az_rad_s.std(), 1e-3, rtol=0.05)


@pytest.mark.parametrize("kernel", KERNELS)
def test_batch_hull_at_odd_stage_times_matches_scalar(kernel):
    """Hull sampled coarser than the plant step (interpolation inside samples), per plant."""
    n, dt = 4, 1e-3
    plist = spread_params(BENCH, n, rel=0.3, seed=3)
    hulls = [sine_pitch(0.03, 1.0 + 0.5 * j, 0.5, 7e-3, accel_z_amp=1.0) for j in range(n)]
    batch = BatchPlant(plist, dt_s=dt, excitation=HullMotionBatch.from_motions(hulls),
                       kernel=kernel)
    plants = [Plant(p, dt_s=dt, excitation=hl) for p, hl in zip(plist, hulls, strict=True)]
    for _ in range(300):
        batch.step(1e3, -2e3)
        for p in plants:
            p.step(1e3, -2e3)
    bt = batch.truth()
    for j, p in enumerate(plants):
        tr = p.truth()
        assert_allclose(bt.q_el_rad[j], tr.q_el_rad, rtol=1e-9, atol=1e-12)
        assert_allclose(bt.theta_el_rad[j], tr.theta_el_rad, rtol=1e-9, atol=1e-12)
    assert_allclose(batch.theta_el_rad, bt.theta_el_rad, rtol=0, atol=0)


def test_hull_motion_batch_checks():
    a = sine_pitch(0.02, 1.0, 1.0, 1e-3)
    b = sine_pitch(0.02, 1.0, 1.0, 2e-3)
    with pytest.raises(ValueError, match="time grid"):
        HullMotionBatch.from_motions([a, b])
    with pytest.raises(ValueError, match="2 hull motions for 3 plants"):
        BatchPlant(BENCH, n=3, excitation=[a, a])
    hb = HullMotionBatch.from_motions([a, a.scaled(2.0)])
    assert hb.pitch_rad.shape == (2, a.t_s.size)
    assert_allclose(hb.motion(1).pitch_rad, 2.0 * a.pitch_rad)


def test_a_seeds_road_is_the_same_bits_in_any_batch_at_any_place():
    """The sweep's rule "a case's result depends on the case alone" starts here: BLAS
    rounds a product by its shape, so the synthesis must not (plant.batch.hull._synthesise).
    Batches of 1, 6, 33 and 70 seeds put seed 7 first, in the middle, last and in a second
    product."""
    from plant.batch.hull import SYNTH_SEEDS

    alone = road_hull_motions("E", 30.0, 0.4, 1e-3, [7]).samples[:, :, 0]
    others = list(range(100, 200))
    for size, place in ((6, 0), (6, 3), (6, 5), (SYNTH_SEEDS + 1, SYNTH_SEEDS),
                        (70, 40), (70, 69)):
        seeds = others[:size - 1]
        seeds.insert(place, 7)
        got = road_hull_motions("E", 30.0, 0.4, 1e-3, seeds).samples[:, :, place]
        assert np.array_equal(got, alone), (size, place)


@pytest.mark.parametrize("speed", [30.0, 0.0])
def test_road_hull_motions_equal_hull_motion_per_seed(speed):
    seeds = [0, 7, 123]
    hb = road_hull_motions("D", speed, 0.5, 1e-3, seeds)
    assert hb.n == 3
    for i, seed in enumerate(seeds):
        ref = hull_motion("D", speed, 0.5, 1e-3, seed)
        got = hb.motion(i)
        assert_allclose(got.t_s, ref.t_s)
        for name in ("yaw_rad", "yaw_rate_rad_s", "yaw_acc_rad_s2", "pitch_rad",
                     "pitch_rate_rad_s", "pitch_acc_rad_s2", "accel_z_m_s2"):
            r = getattr(ref, name)
            assert_allclose(getattr(got, name), r, rtol=0, atol=1e-9 * max(1.0, np.abs(r).max()),
                            err_msg=name)
    if speed:
        assert np.abs(hb.pitch_rad[0] - hb.pitch_rad[1]).max() > 1e-4  # the roads differ


@pytest.mark.parametrize("kernel", KERNELS)
def test_batch_truth_has_the_fields_of_plant_truth_and_their_values(kernel):
    """BatchTruth is PlantTruth with arrays: same field names, same order, same values."""
    from dataclasses import fields

    from plant import PlantTruth
    from plant.batch import BatchMeasurement, BatchTruth
    from plant.plant import Measurement

    assert [f.name for f in fields(BatchTruth)] == [f.name for f in fields(PlantTruth)]
    assert [f.name for f in fields(BatchMeasurement)] == [f.name for f in fields(Measurement)]
    n, dt = 3, 1e-3
    plist = spread_params(BENCH, n, rel=0.2, seed=2)
    for own in (False, True):
        hulls = [sine_pitch(0.02, 1.0 + 0.3 * j, 0.3, dt, yaw_amp_rad=0.01) for j in range(n)]
        batch = BatchPlant(plist, dt_s=dt, excitation=hulls if own else hulls[0],
                           kernel=kernel)
        plants = [Plant(p, dt_s=dt, excitation=hulls[j] if own else hulls[0])
                  for j, p in enumerate(plist)]
        cmd = np.array([1e3, -6e4, 2e4])
        for _ in range(50):
            batch.step(cmd, -cmd)
            for j, p in enumerate(plants):
                p.step(float(cmd[j]), float(-cmd[j]))
        cmd[:] = 0.0  # the batch copied the commands
        bt = batch.truth()
        for f in fields(PlantTruth):
            got = getattr(bt, f.name)
            if f.name in ("tick", "t_s"):
                assert got == getattr(plants[0].truth(), f.name)
                continue
            assert np.shape(got) == (n,), f.name
            for j, p in enumerate(plants):
                assert_allclose(got[j], getattr(p.truth(), f.name), rtol=1e-9, atol=1e-12,
                                err_msg=f.name)


@pytest.mark.parametrize("kernel", KERNELS)
def test_batch_with_per_plant_lag_travel_and_encoders_equals_scalar_plants(kernel):
    """Per-plant lags (some none), travel limits and encoder resolutions (some ideal): the
    elementwise branches of the shared functions, against one scalar Plant each."""
    n, dt = 6, 1e-3
    plist = [params_from_dict({
        "actuator": {"az": {"lag_s": [0.0, 1.5e-3, 3e-3][j % 3]},
                     "el": {"lag_s": [2e-3, 0.0, 1e-3][j % 3]}},
        "travel": {"el_min_rad": -0.03 - 0.01 * j, "el_max_rad": 0.02 + 0.01 * j},
        "sensors": {"az": {"encoder_bits": [0, 12, 20][j % 3]},
                    "el": {"encoder_bits": [16, 0, 20][j % 3]}},
    }, base=p) for j, p in enumerate(spread_params(BENCH, n, rel=0.2, seed=4))]
    batch = BatchPlant(plist, dt_s=dt, kernel=kernel)
    plants = [Plant(p, dt_s=dt) for p in plist]
    rng = np.random.default_rng(5)
    for i in range(600):
        t1 = rng.normal(0, 2e4, n)
        t2 = rng.normal(0, 2e4, n) + 4e4 * np.sign(np.sin(i / 80.0))
        batch.step(t1, t2)
        for j, p in enumerate(plants):
            p.step(float(t1[j]), float(t2[j]))
        if i % 50 == 49:
            bm, bt = batch.measure(), batch.truth()
            for j, p in enumerate(plants):
                m, tr = p.measure(), p.truth()
                assert_allclose([bm.q_az_rad[j], bm.q_el_rad[j]], [m.q_az_rad, m.q_el_rad],
                                rtol=1e-9, atol=1e-12)
                assert_allclose([bt.q_el_rad[j], bt.tau_el_nm[j]], [tr.q_el_rad, tr.tau_el_nm],
                                rtol=1e-9, atol=1e-9)
                assert bt.at_end_stop[j] == tr.at_end_stop
    for j, p in enumerate(plants):
        assert batch.end_stop_hits[j] == p.end_stop_hits
        assert batch.saturations_el[j] == p.saturations_el
    assert batch.end_stop_hits.min() > 0
