"""PID against hand-computed sequences (pid.py docstring gives the discrete law)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from hil.controllers import HoldReference, NominalModel, PidController, PidGains, StepReference
from tests.controllers.meas import Meas


def test_proportional_and_derivative_on_measurement() -> None:
    g = PidGains(Kp=(100.0, 50.0), Ki=(0.0, 0.0), Kd=(10.0, 4.0))
    c = PidController(g, HoldReference(0.3, -0.2))
    # θ̂ = q at the first tick: e = (0.3 - 0.1, -0.2 - 0.0); D = -Kd·ω
    tau = c.update(0.0, Meas(0.1, 0.0, 0.5, -1.0))
    assert_allclose(tau, (100 * 0.2 - 10 * 0.5, 50 * -0.2 - 4 * -1.0), rtol=1e-14)


def test_no_derivative_kick_on_reference_step() -> None:
    g = PidGains(Kp=(100.0, 50.0), Ki=(0.0, 0.0), Kd=(10.0, 4.0))
    for deriv in ("gyro", "filtered"):
        c = PidController(PidGains(**{**g.to_dict(), "derivative": deriv}),
                          StepReference(t_step_s=0.002, step_az_rad=0.2, step_el_rad=0.1))
        still = Meas(0.0, 0.0, 0.0, 0.0)
        taus = [c.update(k * 1e-3, still) for k in range(4)]
        # before the step: 0; after: exactly Kp·Δr, no Kd·Δr/dt spike
        assert taus[0] == taus[1] == (0.0, 0.0)
        assert_allclose(taus[2], (20.0, 5.0), rtol=1e-14)
        assert_allclose(taus[3], (20.0, 5.0), rtol=1e-14)


def test_filtered_derivative_by_hand() -> None:
    g = PidGains(Kp=(0.0, 0.0), Ki=(0.0, 0.0), Kd=(2.0, 3.0), derivative="filtered",
                 derivative_tau_s=0.01)
    c = PidController(g, HoldReference())
    c.update(0.0, Meas(0.0, 0.0, 1.0, -1.0))
    tau = c.update(0.01, Meas(0.0, 0.0, 1.0, -1.0))
    # θ̂ moved by ±0.01; ḋ = (T_f·0 + 0.01)/(T_f + dt) = 0.5 ; D = -Kd·ḋ
    assert_allclose(tau, (-2.0 * 0.5, 3.0 * 0.5), rtol=1e-13)
    for k in range(2, 400):
        tau = c.update(k * 0.01, Meas(0.0, 0.0, 1.0, -1.0))
    assert_allclose(tau, (-2.0, 3.0), rtol=1e-9)  # converges to -Kd·rate


def test_integral_accumulates() -> None:
    g = PidGains(Kp=(1.0, 2.0), Ki=(10.0, 5.0), Kd=(0.0, 0.0))
    c = PidController(g, HoldReference(1.0, -1.0))
    zero = Meas(0.0, 0.0, 0.0, 0.0)
    seq = [c.update(0.1 * k, zero) for k in range(4)]
    # I_k = I_{k-1} + Ki·e·dt, dt = 0 on the first tick: az 0, 1, 2, 3 ; el 0, -0.5, -1, -1.5
    assert_allclose([t[0] for t in seq], [1.0, 2.0, 3.0, 4.0], rtol=1e-14)
    assert_allclose([t[1] for t in seq], [-2.0, -2.5, -3.0, -3.5], rtol=1e-14)
    assert_allclose(c.integral_nm, (3.0, -1.5), rtol=1e-14)


class _Ref:
    """Scripted reference (duck-typed: only reference(t_s))."""

    def __init__(self, values: dict[float, float]) -> None:
        self.values = values

    def reference(self, t_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        r = self.values[round(t_s, 6)]
        return np.array([r, r]), np.zeros(2), np.zeros(2)


def test_conditional_anti_windup_by_hand() -> None:
    # Kp = 1, Ki = 10, limit 1.5, dt = 0.1, e = 1 for 4 ticks then e = -0.5.
    ref = _Ref({0.0: 1.0, 0.1: 1.0, 0.2: 1.0, 0.3: 1.0, 0.4: -0.5})
    lim = dict(Kp=(1.0, 1.0), Ki=(10.0, 10.0), Kd=(0.0, 0.0), tau_max_nm=(1.5, 1.5))
    c = PidController(PidGains(**lim, anti_windup="conditional"), ref)
    w = PidController(PidGains(**lim, anti_windup="none"), ref)
    zero = Meas(0.0, 0.0, 0.0, 0.0)
    integ, tau, integ_w = [], [], []
    for k in range(5):
        tau.append(c.update(0.1 * k, zero)[0])
        integ.append(c.integral_nm[0])
        w.update(0.1 * k, zero)
        integ_w.append(w.integral_nm[0])
    # k=0: dt=0, I=0, τ=1 | k=1: v⁻ = 1 < 1.5 → I = 1, v = 2 → τ = 1.5 (sat)
    # k=2,3: v⁻ = 1 + 1 = 2 ≥ 1.5 and e > 0 → frozen, τ = 1.5
    # k=4: e = -0.5: v⁻ = -0.5 + 1 = 0.5 → I = 1 + 10·(-0.5)·0.1 = 0.5, τ = 0
    assert_allclose(integ, [0.0, 1.0, 1.0, 1.0, 0.5], rtol=1e-14)
    assert_allclose(tau, [1.0, 1.5, 1.5, 1.5, 0.0], atol=1e-14)
    assert c.saturation_count == 3
    # without anti-windup the integral winds up: 0, 1, 2, 3, 2.5
    assert_allclose(integ_w, [0.0, 1.0, 2.0, 3.0, 2.5], rtol=1e-14)


def test_back_calculation_by_hand() -> None:
    ref = _Ref({0.0: 1.0, 0.1: 1.0, 0.2: 1.0})
    g = PidGains(Kp=(1.0, 1.0), Ki=(10.0, 10.0), Kd=(0.0, 0.0), tau_max_nm=(1.5, 1.5),
                 anti_windup="back_calculation", tracking_time_s=(0.5, 0.5))
    c = PidController(g, ref)
    zero = Meas(0.0, 0.0, 0.0, 0.0)
    c.update(0.0, zero)
    c.update(0.1, zero)  # v⁻ = 1 (unsat) → I = 0 + 0.1·10 = 1
    c.update(0.2, zero)  # v⁻ = 2, sat 1.5 → I = 1 + 0.1·(10 + (1.5 - 2)/0.5) = 1.9
    assert c.integral_nm[0] == pytest.approx(1.9, rel=1e-14)


def test_default_tracking_time_is_astrom() -> None:
    c = PidController(PidGains(), HoldReference())
    # √(Ti·Td), Ti = Kp/Ki, Td = Kd/Kp with the paper's gains
    assert_allclose(c.tracking_time_s, (math.sqrt(1.5 * 35 / 1200), math.sqrt(1.5 * 17 / 900)))


def test_reset_clears_state() -> None:
    g = PidGains(tau_max_nm=(1.0, 1.0), anti_windup="none")
    c = PidController(g, HoldReference(1.0, 1.0))
    for k in range(5):
        c.update(0.001 * k, Meas(0.0, 0.0, 0.1, 0.1))
    assert c.integral_nm != (0.0, 0.0) and c.saturation_count > 0
    c.reset()
    assert c.integral_nm == (0.0, 0.0) and c.saturation_count == 0
    assert c.estimator.theta_az_rad == 0.0
    # after reset the first tick re-initialises θ̂ from the encoder
    fresh = PidController(g, HoldReference(1.0, 1.0))
    m = Meas(0.3, 0.2, 0.0, 0.0)
    assert c.update(5.0, m) == fresh.update(5.0, m)


def test_gravity_feedforward() -> None:
    model = NominalModel(mass_matrix=lambda q: np.eye(2),
                         gravity=lambda q: np.array([0.0, 100.0 * math.cos(q[1])]))
    g = PidGains(Kp=(1.0, 1.0), Ki=(0.0, 0.0), Kd=(0.0, 0.0), gravity_ff=True)
    tau = PidController(g, HoldReference(0.0, 0.0), model).update(0.0, Meas(0.0, 0.5, 0, 0))
    assert_allclose(tau, (0.0, -0.5 + 100.0 * math.cos(0.5)), rtol=1e-14)
    with pytest.raises(ValueError, match="controllers.pid.gravity_ff"):
        PidController(g, HoldReference(), None)


@pytest.mark.parametrize("anti_windup", ["none", "conditional"])
def test_integral_clamp_by_hand(anti_windup: str) -> None:
    """Ki = 100, e = ±0.5 rad, dt = 0.01 s: the integral grows by 0.5 N·m a tick, until
    ±integral_max (1.5 / 0.5 N·m); Kp = Kd = 0 so the torque is the integral itself."""
    g = PidGains(Kp=(0.0, 0.0), Ki=(100.0, 100.0), Kd=(0.0, 0.0), anti_windup=anti_windup,
                 integral_max_nm=(1.5, 0.5), tau_max_nm=(10.0, 10.0))
    # e = (0.5, −0.5) until 0.055 s, then (−0.5, 0.5)
    ref = StepReference(t_step_s=0.055, step_az_rad=-1.0, step_el_rad=1.0, initial_az_rad=0.5,
                        initial_el_rad=-0.5)
    c = PidController(g, ref)
    zero = Meas(0.0, 0.0, 0.0, 0.0)
    seq = [c.update(0.01 * k, zero) for k in range(6)]
    assert [t[0] for t in seq] == pytest.approx([0.0, 0.5, 1.0, 1.5, 1.5, 1.5], abs=1e-15)
    assert [t[1] for t in seq] == pytest.approx([0.0, -0.5, -0.5, -0.5, -0.5, -0.5], abs=1e-15)
    assert c.integral_nm == pytest.approx((1.5, -0.5))
    # the clamp releases at once when the error turns: one tick of e = ∓0.5 takes 0.5 off
    assert c.update(0.06, zero) == pytest.approx((1.0, 0.0), abs=1e-15)


def test_gyro_bias_of_the_drift_calibration_is_subtracted() -> None:
    """A gyro reading only its bias b on a still gun: with b̂ = b the estimate stays put and
    the D term sees no rate; without the calibration θ̂ drifts by b·t."""
    b = (2.4e-5, -2.4e-5)
    g = PidGains(Kp=(1e6, 1e6), Ki=(0.0, 0.0), Kd=(1e5, 1e5))
    cal = PidController(g, HoldReference(), NominalModel(lambda q: np.eye(2),
                                                         gyro_bias_rad_s=b))
    raw = PidController(g, HoldReference())
    biased = Meas(0.0, 0.0, b[0], b[1])
    for k in range(1001):
        t_cal = cal.update(k * 1e-3, biased)
        t_raw = raw.update(k * 1e-3, biased)
    assert t_cal == (0.0, 0.0)
    assert cal.estimator.theta_az_rad == 0.0
    assert raw.estimator.theta_az_rad == pytest.approx(b[0] * 1.0, rel=1e-9)
    # raw: e = −b·t, D = −Kd·b: τ = −Kp·b·1 s − Kd·b
    assert t_raw[0] == pytest.approx(-1e6 * b[0] - 1e5 * b[0], rel=1e-9)
