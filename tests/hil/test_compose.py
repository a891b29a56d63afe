"""The controllers' nominal model: Eq. 1's M(q) plus the reflected rotor inertia."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hil.run.factory import NominalMass
from plant import BENCH, PAPER


@pytest.mark.parametrize("q_el_rad", [-0.157, 0.0, 0.2, 0.349])
def test_float_path_equals_the_matrix_path(q_el_rad):
    for params in (PAPER, BENCH):
        model = NominalMass(params)
        m = model(np.array([0.1, q_el_rad]))
        np.testing.assert_allclose(np.array(model.floats(0.1, q_el_rad)).reshape(2, 2), m,
                                   rtol=1e-13)


def test_paper_model_is_eq1_hand_computed():
    """PAPER-NOTES: M11 = 34 641 kg*m^2 at q2 = 0, M22 = 18 247 kg*m^2, no rotor inertia."""
    m11, m12, m21, m22 = NominalMass(PAPER).floats(0.0, 0.0)
    m1, m2, r1, r2 = 5200.0, 2088.15, 1.05, 5.12
    assert m11 == pytest.approx(0.5 * m1 * r1**2 + m2 * r1**2 + m2 * r1 * r2 + m2 * r2**2 / 3)
    assert m11 == pytest.approx(34_641, abs=1)
    assert m22 == pytest.approx(18_247, abs=1)
    assert m12 == m21 == 0.0


def test_bench_model_adds_the_reflected_rotor_inertia():
    az = BENCH.actuator.az
    el = BENCH.actuator.el
    model = NominalMass(BENCH)
    assert model.jr_az == pytest.approx(az.gear_ratio**2 * az.rotor_inertia_kg_m2)
    # the cylinder motor turns 2*pi/lead per metre of stroke, the stroke r(0) per radian
    lk = el.linkage
    phi = lk.phi0_rad
    r0 = lk.a_m * lk.b_m * math.sin(phi) / math.sqrt(lk.a_m**2 + lk.b_m**2
                                                     - 2 * lk.a_m * lk.b_m * math.cos(phi))
    ratio = 2 * math.pi * r0 / el.lead_m
    assert model.jr_el == pytest.approx(el.rotor_inertia_kg_m2 * ratio**2)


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
