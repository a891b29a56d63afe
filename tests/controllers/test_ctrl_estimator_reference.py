"""Inertial estimator and references."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from hil.controllers import HoldReference, InertialEstimator, StepReference


def test_static_hull_estimate_equals_encoder() -> None:
    # static hull, ideal sensors: gyro = dq/dt. q = 0.3 + 0.2 t - 0.4 t² (rates linear:
    # the trapezoid is exact)
    est = InertialEstimator(1e-3)
    for k in range(1000):
        t = k * 1e-3
        q1, q2 = 0.3 + 0.2 * t - 0.4 * t * t, -0.1 + 0.5 * t * t
        est.update(t, q1, q2, 0.2 - 0.8 * t, 1.0 * t)
        assert_allclose((est.theta_az_rad, est.theta_el_rad), (q1, q2), rtol=0, atol=1e-14)
    assert est.dt_anomaly_count == 0


def test_constant_gyro_rate_grows_linearly() -> None:
    est = InertialEstimator()
    for k in range(11):
        est.update(0.5 + 0.1 * k, 0.2, -0.3, 0.05, -0.02)  # encoder frozen: hull turns
    assert_allclose((est.theta_az_rad, est.theta_el_rad), (0.2 + 0.05, -0.3 - 0.02),
                    rtol=1e-12)


def test_estimator_first_dt_zero_backwards_time_and_anomalies() -> None:
    est = InertialEstimator(1e-3)
    assert est.update(3.0, 0.0, 0.0, 1.0, 1.0) == 0.0
    assert est.update(3.001, 0.0, 0.0, 1.0, 1.0) == pytest.approx(1e-3)
    est.update(3.005, 0.0, 0.0, 1.0, 1.0)  # overrun: 4 ms
    est.update(3.005, 0.0, 0.0, 1.0, 1.0)  # repeat: 0 ms
    assert est.dt_anomaly_count == 2
    with pytest.raises(ValueError, match="backwards"):
        est.update(3.0, 0.0, 0.0, 0.0, 0.0)
    with pytest.raises(ValueError):
        InertialEstimator(0.0)


def test_step_reference_is_eq16() -> None:
    r = StepReference()
    assert r.sample(1.999) == (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    assert r.sample(2.0) == (0.2, 0.1, 0.0, 0.0, 0.0, 0.0)
    qd, dqd, ddqd = r.reference(5.0)
    assert_allclose(qd, (0.2, 0.1))
    assert not np.any(dqd) and not np.any(ddqd)
    r2 = StepReference(step_az_rad=-0.1, step_el_rad=0.05, t_step_s=1.0, initial_el_rad=0.02)
    assert r2.sample(1.0)[:2] == (-0.1, pytest.approx(0.07))
    assert StepReference(1.0, 0.3, 0.4).sample(1.0)[:2] == (0.3, 0.4)  # (t_step_s, az, el)


def test_hold_reference() -> None:
    assert HoldReference().sample(123.0) == (0.0,) * 6
    qd, _, _ = HoldReference(0.1, -0.2).reference(0.0)
    assert_allclose(qd, (0.1, -0.2))
