"""The controllers' nominal model (hil/config/model.py): Eq. 1's M(q) plus the reflected
rotor inertia, the static unbalance, derived from the nominal plant."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hil.config.model import model_from_plant
from plant import BENCH, PAPER, dynamics


@pytest.mark.parametrize("q_el_rad", [-0.157, 0.0, 0.2, 0.349])
def test_float_path_equals_the_matrix_path_and_eq1(q_el_rad):
    for params in (PAPER, BENCH):
        model = model_from_plant(params)
        m = model.mass_matrix()(np.array([0.1, q_el_rad]))
        np.testing.assert_allclose(np.array(model.mass_floats(0.1, q_el_rad)).reshape(2, 2), m,
                                   rtol=1e-13)
        rotors = np.diag([model.rotor_az_kg_m2, model.rotor_el_kg_m2])
        np.testing.assert_allclose(m - rotors, dynamics.mass_matrix([0.1, q_el_rad], params),
                                   rtol=1e-13)


def test_paper_model_is_eq1_hand_computed():
    """PAPER-NOTES: M11 = 34 641 kg*m^2 at q2 = 0, M22 = 18 247 kg*m^2, no rotor inertia;
    no equilibrator, so the whole G2 = ½m2·g·R2 = 52 387.5 N*m (g = 9.80) is unbalance."""
    model = model_from_plant(PAPER)
    m11, m12, m21, m22 = model.mass_floats(0.0, 0.0)
    m1, m2, r1, r2 = 5200.0, 2088.15, 1.05, 5.12
    assert m11 == pytest.approx(0.5 * m1 * r1**2 + m2 * r1**2 + m2 * r1 * r2 + m2 * r2**2 / 3)
    assert m11 == pytest.approx(34_641, abs=1)
    assert m22 == pytest.approx(18_247, abs=1)
    assert m12 == m21 == 0.0
    assert model.unbalance_nm == pytest.approx(0.5 * m2 * 9.80 * r2)
    assert model.gyro_bias_rad_s == (0.0, 0.0)


def test_bench_model_adds_the_reflected_rotor_inertia_and_the_residual_unbalance():
    az = BENCH.actuator.az
    el = BENCH.actuator.el
    model = model_from_plant(BENCH)
    assert model.rotor_az_kg_m2 == pytest.approx(az.gear_ratio**2 * az.rotor_inertia_kg_m2)
    # the cylinder motor turns 2*pi/lead per metre of stroke, the stroke r(0) per radian
    lk = el.linkage
    phi = lk.phi0_rad
    r0 = lk.a_m * lk.b_m * math.sin(phi) / math.sqrt(lk.a_m**2 + lk.b_m**2
                                                     - 2 * lk.a_m * lk.b_m * math.cos(phi))
    ratio = 2 * math.pi * r0 / el.lead_m
    assert model.rotor_el_kg_m2 == pytest.approx(el.rotor_inertia_kg_m2 * ratio**2)
    # spring equilibrator leaving 5 %: 0.05·m2·g·R2/2 = 2619.4 N*m
    assert model.unbalance_nm == pytest.approx(0.05 * 2088.15 * 9.80 * 5.12 / 2)
    assert model.coulomb_nm == (600.0, 300.0) and model.viscous_nm_s_rad == (200.0, 100.0)
    assert model.gyro_bias_rad_s == (2.4e-5, -2.4e-5)
    np.testing.assert_allclose(model.gravity([0.0, 0.3]), [0.0, model.unbalance_nm
                                                           * math.cos(0.3)])
    np.testing.assert_allclose(model.gravity([0.0, 0.3]), dynamics.gravity([0.0, 0.3], BENCH))


def test_road_scenario_holds_the_initial_direction():
    """The hull attitude starts at zero; its rates are the road model's, untouched."""
    from hil.config import scenarios
    from plant.road import hull_motion

    spec = scenarios.ScenarioSpec(name="road", road_class="E", speed_kmh=30, seed=4)
    sc = scenarios.build(spec, 1e-3)
    raw = hull_motion("E", 30, sc.duration_s + 2e-3, 1e-3, 4)
    assert abs(raw.pitch_rad[0]) > 1e-4  # the guard: the raw road does start tilted
    assert sc.excitation.pitch_rad[0] == 0.0 and sc.excitation.yaw_rad[0] == 0.0
    np.testing.assert_array_equal(sc.excitation.pitch_rate_rad_s, raw.pitch_rate_rad_s)
    np.testing.assert_allclose(sc.excitation.pitch_rad - raw.pitch_rad, -raw.pitch_rad[0])
