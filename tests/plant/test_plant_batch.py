"""BatchPlant (numpy arrays) equals N scalar Plants (floats), parameters differing per plant."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose
from plant_helpers import sine_pitch

from plant import BENCH, PAPER, Plant, params_from_dict
from plant.batch import BatchPlant, spread_params


@pytest.mark.parametrize("base", [BENCH, PAPER, params_from_dict(
    {"actuator": {"az": {"backlash": {"enabled": True}}}})], ids=["bench", "paper", "backlash"])
def test_batch_equals_scalar_plants(base):
    n, dt = 6, 1e-3
    plist = spread_params(base, n, rel=0.3, seed=11)
    assert len({p.body.m2_kg for p in plist}) == n
    hull = sine_pitch(0.02, 1.1, 1.0, dt, yaw_amp_rad=0.01, accel_z_amp=1.5)
    batch = BatchPlant(plist, dt_s=dt, excitation=hull)
    plants = [Plant(p, dt_s=dt, excitation=hull) for p in plist]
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
        for name in ("q_az_rad", "q_el_rad", "dq_az_rad_s", "dq_el_rad_s", "theta_el_rad",
                     "omega_az_rad_s", "tau_az_nm", "tau_el_nm", "motor_az_rad"):
            assert_allclose(getattr(bt, name)[j], getattr(tr, name), rtol=1e-9, atol=1e-9,
                            err_msg=name)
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
