"""Eq. 1 against hand values, an independent Christoffel derivation and energy conservation."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from plant import PAPER, Plant, params_from_dict
from plant.dynamics import (
    coefficients,
    coriolis,
    derivative,
    flags,
    friction,
    gravity,
    mass_matrix,
)

FREE = {"travel": {"el_min_rad": -math.inf, "el_max_rad": math.inf}}


def test_hand_computed_values_paper_notes():
    assert_allclose(mass_matrix([0.0, 0.0], PAPER)[0, 0], 34641, rtol=1e-4)
    assert_allclose(mass_matrix([0.0, math.radians(20)], PAPER)[0, 0], 31830, rtol=1e-4)
    assert_allclose(mass_matrix([0.0, math.pi / 2], PAPER)[0, 0], 5169, rtol=1e-3)
    assert_allclose(mass_matrix([0.0, 0.0], PAPER)[1, 1], 18247, rtol=1e-4)
    # ½·m2·g·R2 with the printed g = 9.80 is 52 387.5 N·m; PAPER-NOTES' 52 441 is g = 9.81.
    assert_allclose(gravity([0.0, 0.0], PAPER), [0.0, 0.5 * 2088.15 * 9.80 * 5.12], rtol=1e-12)
    g981 = params_from_dict({"body": {"g_m_s2": 9.81}}, base=PAPER)
    assert_allclose(gravity([0.0, 0.0], g981)[1], 52441, rtol=1e-4)
    assert_allclose(gravity([0.0, 0.5], PAPER)[1], 52387.5 * math.cos(0.5), rtol=1e-6)
    assert_allclose(friction([0.3, -0.2], PAPER), [0.0, 0.0])


@pytest.mark.parametrize("q2", np.linspace(-math.pi, math.pi, 37))
def test_mass_matrix_symmetric_positive_definite(q2):
    m = mass_matrix([0.7, q2], PAPER)
    assert_allclose(m, m.T)
    assert np.all(np.linalg.eigvalsh(m) > 0)


def _christoffel(q, dq, h=1e-6):
    """c_i = Σ_jk (∂M_ij/∂q_k − ½ ∂M_jk/∂q_i) q̇_j q̇_k with ∂M by central differences."""
    q = np.asarray(q, float)
    dm = []
    for k in range(2):
        e = np.zeros(2)
        e[k] = h
        dm.append((mass_matrix(q + e, PAPER) - mass_matrix(q - e, PAPER)) / (2 * h))
    c = np.zeros(2)
    for i in range(2):
        for j in range(2):
            for k in range(2):
                c[i] += (dm[k][i, j] - 0.5 * dm[i][j, k]) * dq[j] * dq[k]
    return c


@pytest.mark.parametrize("q, dq", [([0.0, 0.3], [1.0, -2.0]), ([1.0, -0.15], [0.4, 0.7]),
                                   ([0.0, 1.2], [-3.0, 0.5]), ([2.0, 0.0], [1.0, 1.0])])
def test_coriolis_equals_christoffel_derivation(q, dq):
    assert_allclose(coriolis(q, dq, PAPER), _christoffel(q, dq), rtol=1e-6, atol=1e-6)


def test_printed_c_matrix_times_dq_equals_coriolis_vector():
    # The paper's printed C entries (Sec. 2.1), multiplied by q̇.
    m2, r1, r2 = 2088.15, 1.05, 5.12
    q2, dq1, dq2 = 0.4, 0.9, -1.3
    c11 = -m2 * r1 * r2 * math.sin(q2) * dq2
    c12 = -(1 / 3) * m2 * r2**2 * math.sin(2 * q2) * dq1
    c21 = (0.5 * m2 * r1 * r2 * math.sin(q2) + (1 / 6) * m2 * r2**2 * math.sin(2 * q2)) * dq1
    printed = np.array([[c11, c12], [c21, 0.0]]) @ np.array([dq1, dq2])
    assert_allclose(coriolis([0, q2], [dq1, dq2], PAPER), printed, rtol=1e-12)


def _eq1_accel(p, q, dq, tau):
    """q̈ = M⁻¹(τ − C q̇ − G − F − τd), Eq. 1, with the public terms and a full 2×2 solve."""
    td = np.array([p.disturbance.tau_az_nm, p.disturbance.tau_el_nm])
    rhs = np.asarray(tau) - coriolis(q, dq, p) - gravity(q, p) - friction(dq, p) - td
    return np.linalg.solve(mass_matrix(q, p), rhs)


@pytest.mark.parametrize("extra", [{}, {"friction": {"az": {"coulomb_nm": 500, "static_nm": 800,
                                                           "viscous_nm_s_rad": 50},
                                                    "el": {"coulomb_nm": 100, "static_nm": 100}},
                                        "disturbance": {"tau_az_nm": 300, "tau_el_nm": -70}}])
def test_derivative_reduces_to_eq1_without_hull_and_rotor(extra):
    p = params_from_dict(extra, base=PAPER)
    k, fl = coefficients(p), flags(p)
    for q, dq, tau in [([0.1, 0.2], [0.5, -0.3], [1e4, 2e4]), ([0, -0.1], [0.0, 0.02], [0, 0])]:
        a1, a2, _ = derivative(math, k, fl, q[1], dq[0], dq[1], 0.0, 0.0, tau[0], tau[1],
                               0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        assert_allclose([a1, a2], _eq1_accel(p, q, dq, tau), rtol=1e-12, atol=1e-12)


def test_derivative_same_on_numpy_arrays_and_floats():
    p = params_from_dict({"friction": {"az": {"coulomb_nm": 50, "static_nm": 80}}}, base=PAPER)
    k, fl = coefficients(p), flags(p)
    q2 = np.linspace(-0.2, 0.3, 7)
    w1, w2 = np.linspace(-1, 1, 7), np.linspace(0.5, -0.5, 7)
    vec = derivative(np, k, fl, q2, w1, w2, 0 * q2, 0 * q2, 1e3, -2e3, 0.1, 0.2, 0.01, 0.03,
                     -0.4, 0.5)
    for i in range(7):
        sc = derivative(math, k, fl, float(q2[i]), float(w1[i]), float(w2[i]), 0.0, 0.0, 1e3,
                        -2e3, 0.1, 0.2, 0.01, 0.03, -0.4, 0.5)
        assert_allclose([vec[0][i], vec[1][i]], sc[:2], rtol=1e-13)


def _energy(p, tr, with_gravity, jr=(0.0, 0.0)):
    m = mass_matrix([tr.q_az_rad, tr.q_el_rad], p) + np.diag(jr)
    dq = np.array([tr.dq_az_rad_s, tr.dq_el_rad_s])
    e = 0.5 * dq @ m @ dq
    if with_gravity:
        e += p.body.m2_kg * p.body.g_m_s2 * (p.body.r2_m / 2) * math.sin(tr.q_el_rad)
    return e


@pytest.mark.parametrize("with_gravity", [False, True])
def test_energy_conserved_paper_large_motion(with_gravity):
    over = dict(FREE)
    if not with_gravity:
        over["body"] = {"g_m_s2": 0.0}
    p = params_from_dict(over, base=PAPER)
    plant = Plant(p, dt_s=1e-3)
    plant.reset(q_az_rad=0.0, q_el_rad=0.3, dq_az_rad_s=2.0, dq_el_rad_s=-1.5)
    e0 = _energy(p, plant.truth(), with_gravity)
    q2_seen = []
    for _ in range(3000):
        plant.step(0.0, 0.0)
        q2_seen.append(plant.truth().q_el_rad)
    assert max(q2_seen) - min(q2_seen) > 1.0  # large motion through the cos q2 terms
    assert_allclose(_energy(p, plant.truth(), with_gravity), e0, rtol=1e-6)


def test_energy_conserved_with_rotor_inertia_and_varying_cylinder_ratio():
    """Reflected rotor inertias (Jr2 varies with q2 through r(q2)): ½q̇ᵀ(M + Jr(q))q̇ is
    conserved only if the ½·dJr2/dq2·q̇2² term is right."""
    p = params_from_dict({
        "body": {"g_m_s2": 0.0},
        "friction": {"az": {"viscous_nm_s_rad": 0, "coulomb_nm": 0, "static_nm": 0},
                     "el": {"viscous_nm_s_rad": 0, "coulomb_nm": 0, "static_nm": 0}},
        "equilibrator": {"enabled": False},
        "actuator": {"az": {"lag_s": 0.0}, "el": {"lag_s": 0.0, "rotor_inertia_kg_m2": 0.05}},
        "travel": {"el_min_rad": -1.0, "el_max_rad": 1.0},
    })
    lk = p.actuator.el.linkage
    plant = Plant(p, dt_s=1e-3)
    plant.reset(q_el_rad=-0.4, dq_az_rad_s=0.5, dq_el_rad_s=0.25)

    def jr(tr):
        phi = lk.phi0_rad + tr.q_el_rad
        length = math.sqrt(lk.a_m**2 + lk.b_m**2 - 2 * lk.a_m * lk.b_m * math.cos(phi))
        r = lk.a_m * lk.b_m * math.sin(phi) / length
        n_el = 2 * math.pi * r / p.actuator.el.lead_m
        return (p.actuator.az.reflected_inertia_kg_m2,
                n_el**2 * p.actuator.el.rotor_inertia_kg_m2)

    tr0 = plant.truth()
    e0 = _energy(p, tr0, False, jr(tr0))
    for _ in range(3000):
        plant.step(0.0, 0.0)
    tr = plant.truth()
    assert tr.q_el_rad - tr0.q_el_rad > 0.4
    assert abs(jr(tr)[1] - jr(tr0)[1]) > 0.05 * jr(tr0)[1]  # the ratio really varied
    assert_allclose(_energy(p, tr, False, jr(tr)), e0, rtol=1e-7)
