"""Actuator limits, lag, linkage geometry, backlash and end stops."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from plant import BENCH, PAPER, Plant, params_from_dict
from plant.actuators import cylinder_length, dead_zone, torque_arm

NO_FRICTION = {"friction": {ax: {"viscous_nm_s_rad": 0, "coulomb_nm": 0, "static_nm": 0}
                            for ax in ("az", "el")}}


def _bench(**over):
    d = {**NO_FRICTION, "body": {"g_m_s2": 0.0}, "equilibrator": {"enabled": False}}
    for k, v in over.items():
        d[k] = v
    return params_from_dict(d)


def test_torque_arm_matches_geometry_and_is_dl_dq():
    lk = BENCH.actuator.el.linkage
    for q2 in np.radians([-9.0, 0.0, 10.0, 20.0]):
        phi = lk.phi0_rad + q2
        gun = lk.a_m * np.array([math.cos(phi), math.sin(phi)])  # attachment on the gun
        turret = np.array([lk.b_m, 0.0])  # attachment on the turret
        d = gun - turret
        arm = abs(gun[0] * d[1] - gun[1] * d[0]) / np.linalg.norm(d)  # distance pivot-line
        r, dr = torque_arm(math, q2, lk.a_m, lk.b_m, lk.phi0_rad)
        assert_allclose(r, arm, rtol=1e-12)
        h = 1e-6
        dl = (cylinder_length(math, q2 + h, lk.a_m, lk.b_m, lk.phi0_rad)
              - cylinder_length(math, q2 - h, lk.a_m, lk.b_m, lk.phi0_rad)) / (2 * h)
        assert_allclose(r, dl, rtol=1e-7)
        r_p, _ = torque_arm(math, q2 + h, lk.a_m, lk.b_m, lk.phi0_rad)
        r_m, _ = torque_arm(math, q2 - h, lk.a_m, lk.b_m, lk.phi0_rad)
        assert_allclose(dr, (r_p - r_m) / (2 * h), rtol=1e-6, atol=1e-9)


def test_lag_step_reaches_63_percent_at_time_constant():
    p = _bench(actuator={"az": {"lag_s": 5e-3}, "el": {"lag_s": 5e-3}})
    plant = Plant(p, dt_s=1e-3)
    for _ in range(5):
        plant.step(10_000.0, 8_000.0)
    tr = plant.truth()
    assert_allclose(tr.tau_az_nm, 10_000.0 * (1 - math.exp(-1)), rtol=1e-12)
    # elevation: joint torque demand converted at r(q2 at tick start); q2 barely moved
    assert_allclose(tr.tau_el_nm, 8_000.0 * (1 - math.exp(-1)), rtol=1e-3)
    for _ in range(100):
        plant.step(10_000.0, 8_000.0)
    assert_allclose(plant.truth().tau_az_nm, 10_000.0, rtol=1e-8)


def test_no_lag_paper_applies_command_exactly():
    plant = Plant(PAPER)
    plant.step(1234.5, -678.9)
    tr = plant.truth()
    assert (tr.tau_az_nm, tr.tau_el_nm) == (1234.5, -678.9)
    assert not tr.saturated_az and not tr.saturated_el and plant.saturations == 0


def test_saturation_limits_and_counts():
    p = _bench(actuator={"az": {"lag_s": 0.0}, "el": {"lag_s": 0.0}})
    plant = Plant(p)
    for _ in range(3):
        plant.step(1e6, -1e6)
    tr = plant.truth()
    assert tr.saturated_az and tr.saturated_el
    assert plant.saturations_az == 3 and plant.saturations_el == 3
    assert_allclose(tr.tau_az_nm, 500 * 0.9 * 110.0, rtol=1e-12)
    # elevation: min(force limit, motor limit) through r(q2)
    lk, el = p.actuator.el.linkage, p.actuator.el
    r, _ = torque_arm(math, tr.q_el_rad, lk.a_m, lk.b_m, lk.phi0_rad)
    f_by_motor = 2 * math.pi * el.screw_efficiency * el.motor_torque_max_nm / el.lead_m
    assert_allclose(tr.tau_el_nm, -min(el.force_max_n, f_by_motor) * r, rtol=1e-9)
    plant.step(100.0, 100.0)
    assert not plant.truth().saturated_az and plant.saturations_az == 3


def test_end_stops_hold_and_count():
    plant = Plant(PAPER)  # gravity, no equilibrator: the gun falls onto −9°
    for _ in range(2000):
        plant.step(0.0, 0.0)
        assert plant.truth().q_el_rad >= math.radians(-9.0)
    tr = plant.truth()
    assert tr.at_end_stop and tr.q_el_rad == math.radians(-9.0) and tr.dq_el_rad_s == 0.0
    assert plant.end_stop_hits == 1
    for _ in range(3000):  # drive it up onto +20°
        plant.step(0.0, 3e5)
    tr = plant.truth()
    assert tr.at_end_stop and tr.q_el_rad == math.radians(20.0) and tr.dq_el_rad_s == 0.0
    assert plant.end_stop_hits == 2


def test_dead_zone():
    assert_allclose(dead_zone(np.array([-3.0, -1.0, -0.5, 0.0, 0.5, 1.0, 3.0]), 1.0),
                    [-2.0, 0.0, 0.0, 0.0, 0.0, 0.0, 2.0])
    assert dead_zone(0.2, 0.0) == 0.2


def _backlash(alpha, stiff=2e7):
    return _bench(actuator={"az": {"lag_s": 0.0, "backlash": {
        "enabled": True, "half_gap_rad": alpha, "stiffness_nm_rad": stiff,
        "damping_nm_s_rad": 2e4}}})


def test_backlash_motor_crosses_the_gap_before_the_turret_moves():
    alpha = 1e-3
    p = _backlash(alpha)
    plant = Plant(p, dt_s=1e-4)
    tau = 5_000.0  # joint-side command; the motor side alone has Jr = N²·Jm = 2500 kg·m²
    t_close = math.sqrt(2 * alpha * p.actuator.az.reflected_inertia_kg_m2 / tau)
    n_free = int(t_close / 1e-4) - 2
    for _ in range(n_free):
        plant.step(tau, 0.0)
    tr = plant.truth()
    assert tr.q_az_rad == 0.0 and tr.tau_az_nm == 0.0
    t = n_free * 1e-4
    assert_allclose(tr.motor_az_rad, 0.5 * tau / p.actuator.az.reflected_inertia_kg_m2 * t * t,
                    rtol=1e-9)
    for _ in range(2000):
        plant.step(tau, 0.0)
    assert plant.truth().q_az_rad > 0.0 and plant.truth().tau_az_nm > 0.0


def test_zero_gap_stiff_backlash_approaches_rigid_drive():
    rigid = Plant(_bench(actuator={"az": {"lag_s": 0.0}}), dt_s=1e-4)
    soft = Plant(_backlash(0.0, stiff=2e8), dt_s=1e-4)
    for _ in range(5000):
        rigid.step(20_000.0, 0.0)
        soft.step(20_000.0, 0.0)
    assert_allclose(soft.truth().q_az_rad, rigid.truth().q_az_rad, rtol=2e-3)


@pytest.mark.parametrize("bad", [{"half_gap_rad": -1e-3}, {"stiffness_nm_rad": 0.0}])
def test_backlash_validation(bad):
    with pytest.raises(ValueError, match=r"actuator\.az\.backlash\."):
        params_from_dict({"actuator": {"az": {"backlash": {"enabled": True, **bad}}}})


def test_no_lag_constant_torque_gives_the_exact_parabola():
    # g = 0 and q2 = 0: Cq̇ vanishes, so q1 = ½·τ/M11·t² (RK4 is exact for it).
    p = params_from_dict({"body": {"g_m_s2": 0.0}}, base=PAPER)
    plant = Plant(p, dt_s=1e-3)
    for _ in range(500):
        plant.step(34_641.0, 0.0)
    m11 = 0.5 * 5200 * 1.05**2 + 2088.15 * 1.05**2 + 2088.15 * 1.05 * 5.12 + 2088.15 * 5.12**2 / 3
    assert_allclose(plant.truth().q_az_rad, 0.5 * 34_641.0 / m11 * 0.5**2, rtol=1e-12)
    assert plant.truth().q_el_rad == 0.0
