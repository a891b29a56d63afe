"""Hull coupling: what disturbs the gun's inertial angle when the hull moves, and what not."""

from __future__ import annotations

import math

import pytest
from numpy.testing import assert_allclose
from plant_helpers import sine_pitch

from plant import BENCH, PAPER, Plant, params_from_dict
from plant.dynamics import mass_matrix

DT = 1e-3
HULL = sine_pitch(0.02, 1.0, 3.0, DT, yaw_amp_rad=0.01, accel_z_amp=2.0)

# frictionless, Jr = 0, ideal actuators, gun balanced by a counter-mass (u = 0)
BALANCED = {"equilibrator": {"enabled": True, "unbalance": 0.0, "kind": "mass"}}


def _inertial_excursion(params, hull=HULL, seconds=3.0):
    plant = Plant(params, dt_s=DT, excitation=hull)
    worst = [0.0, 0.0]
    for _ in range(int(seconds / DT)):
        plant.step(0.0, 0.0)
        tr = plant.truth()
        worst[0] = max(worst[0], abs(tr.theta_az_rad))
        worst[1] = max(worst[1], abs(tr.theta_el_rad))
    return worst


def test_balanced_frictionless_gun_keeps_its_inertial_angle():
    worst = _inertial_excursion(params_from_dict(BALANCED, base=PAPER))
    # exact physics gives 0; what is left is the O(dt²) linear interpolation of the sampled
    # hull rates at the RK4 stages (~1e-7 rad), far below an encoder count (6 µrad)
    assert worst[0] < 1e-6 and worst[1] < 1e-6
    # the relative angles did move: the hull really moved under the gun
    plant = Plant(params_from_dict(BALANCED, base=PAPER), dt_s=DT, excitation=HULL)
    for _ in range(250):
        plant.step(0.0, 0.0)
    assert abs(plant.truth().q_el_rad) > 0.01


def test_spring_equilibrator_without_heave_nearly_keeps_it():
    # A spring balances m2·l·g·cos q2 on the relative angle; gravity acts on cos(q2 + θ):
    # the residual m2·l·g·(cos(q2+θ) − cos q2) ~ ½·m2·l·g·θ² is second order in θ.
    hull = sine_pitch(0.02, 1.0, 3.0, DT)
    p = params_from_dict({"equilibrator": {"enabled": True, "unbalance": 0.0}}, base=PAPER)
    worst = _inertial_excursion(p, hull=hull)
    bound = 0.5 * 52387.5 * (2 * 0.02)**2 / 18247 * 0.5 * 3.0**2  # ½·(τ/M22)·t²
    assert 0 < worst[1] < bound


@pytest.mark.parametrize("what, over", [
    ("friction", {"friction": {"az": {"viscous_nm_s_rad": 200, "coulomb_nm": 600,
                                      "static_nm": 900},
                               "el": {"viscous_nm_s_rad": 100, "coulomb_nm": 300,
                                      "static_nm": 450}}}),
    ("rotor inertia", {"actuator": {"az": {"gear_ratio": 500, "rotor_inertia_kg_m2": 0.01},
                                    "el": {"rotor_inertia_kg_m2": 500.0}}}),
    ("unbalance", {"equilibrator": {"enabled": True, "unbalance": 0.05, "kind": "mass"}}),
])
def test_each_coupling_path_disturbs_the_gun(what, over):
    d = {**BALANCED, **over}
    worst = _inertial_excursion(params_from_dict(d, base=PAPER))
    if what == "unbalance":  # gravity on elevation only
        assert worst[1] > 1e-3
    else:
        assert worst[0] > 1e-4 and worst[1] > 1e-4, worst


def test_turret_angular_momentum_conserved_under_hull_pitch():
    """d/dt(M11(q2)·(q̇1 + ψ̇)) = 0 with no torque about the turret axis, while the relative
    elevation (hence M11) changes with the hull pitch."""
    p = params_from_dict({**BALANCED, "body": {"g_m_s2": 0.0},
                          "travel": {"el_min_rad": -math.inf, "el_max_rad": math.inf}},
                         base=PAPER)
    hull = sine_pitch(0.3, 0.7, 3.0, DT)
    plant = Plant(p, dt_s=DT, excitation=hull)
    plant.reset(q_el_rad=0.1, dq_az_rad_s=1.0, dq_el_rad_s=0.3)

    def momentum():
        tr = plant.truth()
        return mass_matrix([0, tr.q_el_rad], p)[0, 0] * tr.omega_az_rad_s

    l0, m0 = momentum(), mass_matrix([0, 0.1], p)[0, 0]
    for _ in range(2500):
        plant.step(0.0, 0.0)
    assert abs(mass_matrix([0, plant.truth().q_el_rad], p)[0, 0] - m0) > 0.01 * m0
    assert_allclose(momentum(), l0, rtol=1e-10)


def test_spring_equilibrated_gun_feels_heave_on_the_full_m2_l():
    """Spring equilibrator: a_z acts on m2·l_cm (the spring does not feel it); counter-mass:
    only on the unbalance u·m2·l_cm. Initial q̈2 from a constant a_z, by hand."""
    a_z = 2.0
    hull = sine_pitch(0.0, 1.0, 1.0, DT, accel_z_amp=0.0)
    hull = type(hull)(**{**hull.__dict__, "accel_z_m_s2": hull.t_s * 0 + a_z})
    for kind, expect in (("spring", -2088.15 * 2.56 * a_z),
                         ("mass", -0.05 * 2088.15 * 2.56 * a_z)):
        p = params_from_dict({"equilibrator": {"enabled": True, "unbalance": 0.05,
                                               "kind": kind}}, base=PAPER)
        plant = Plant(p, dt_s=1e-4, excitation=hull)
        plant.step(0.0, 0.05 * 2088.15 * 2.56 * 9.80)  # cancel the gravity unbalance
        acc = plant.truth().dq_el_rad_s / 1e-4
        assert_allclose(acc, expect / (2088.15 * 5.12**2 / 3), rtol=1e-3)
    assert BENCH.equilibrator.kind == "spring"
