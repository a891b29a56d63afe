"""The paper's SMC-RBF (smc_rbf_paper) / plain SMC against values computed by hand from
Eqs. 3, 10, 13, 14, 15."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from hil.controllers import (
    PAPER_GAINS,
    HoldReference,
    NominalModel,
    PaperSmcRbfController,
    PaperSmcRbfGains,
    PlainSmcController,
    SmcGains,
    StepReference,
)
from hil.controllers.smc import switch
from hil.controllers.smc_rbf_paper import rbf_layer
from tests.controllers.meas import Meas

M_HAND = np.array([[10.0, 1.0], [1.0, 5.0]])
MODEL = NominalModel(mass_matrix=lambda q: M_HAND)

# A small hand example: 3 nodes, b = 2, boundary layer sat.
SMALL = PaperSmcRbfGains(Lambda=(2.0, 3.0), gamma=(5.0, 6.0), nu=(3.0, 4.0), switching="sat",
                    phi=(1.0, 2.0), Gamma=(2.0, 4.0), centres=(-1.0, 0.0, 1.0), b=2.0)
REF = HoldReference(az_rad=1.5, el_rad=-0.5)
MEAS = Meas(1.0, 0.0, 0.2, -0.1)


def test_sigma_by_hand() -> None:
    # x = [e1, e2, q1, q2] = [0.5, -0.5, 1.0, 0.0]; 2b² = 8
    # c = -1: 1.5² + 0.5² + 2² + 1² = 7.5 ; c = 0: 0.25 + 0.25 + 1 + 0 = 1.5
    # c = +1: 0.5² + 1.5² + 0² + 1² = 3.5
    expected = [math.exp(-7.5 / 8), math.exp(-1.5 / 8), math.exp(-3.5 / 8)]
    assert_allclose(rbf_layer((0.5, -0.5, 1.0, 0.0), (-1.0, 0.0, 1.0), 2.0), expected,
                    rtol=1e-15)


def test_sigma_paper_centres_decay_not_grow() -> None:
    # Eq. 15 printed exp(+...): with the sign fixed every node is <= 1, = 1 only at its centre.
    sig = rbf_layer((0.0, 0.0, 0.0, 0.0), PAPER_GAINS["smc_rbf_paper"].centres, 8.0)
    assert_allclose(sig, [math.exp(-4 * j * j / 128) for j in range(-3, 4)], rtol=1e-15)
    assert max(sig) == 1.0


def test_first_tick_torque_by_hand() -> None:
    c = PaperSmcRbfController(SMALL, REF, MODEL)
    tau = c.update(0.0, MEAS)
    # e = (0.5, -0.5); s1 = -0.2 + 2*0.5 = 0.8 ; s2 = 0.1 + 3*(-0.5) = -1.4
    # sat: 0.8/1 = 0.8 ; -1.4/2 = -0.7
    # a1 = 3*0.8 + 5*0.8 = 6.4 ; a2 = 4*(-0.7) + 6*(-1.4) = -11.2 ; W = 0 at start
    # tau = M a = (10*6.4 - 11.2, 6.4 - 5*11.2)
    assert_allclose(c.s, (0.8, -1.4), rtol=1e-14)
    assert_allclose(tau, (52.8, -49.6), rtol=1e-14)


def test_one_weight_update_and_second_torque_by_hand() -> None:
    c = PaperSmcRbfController(SMALL, REF, MODEL)
    c.update(0.0, MEAS)
    tau = c.update(0.01, MEAS)
    sig0 = np.array([math.exp(-7.5 / 8), math.exp(-1.5 / 8), math.exp(-3.5 / 8)])
    # explicit Euler of Eq. 10, Γ on the right: W = dt * σ0 s0ᵀ Γ⁻¹
    w_expected = np.column_stack([0.01 * sig0 * 0.8 / 2.0, 0.01 * sig0 * (-1.4) / 4.0])
    assert_allclose(c.W, w_expected, rtol=1e-14)
    # tick 2: θ̂ = q0 + dt*ω (trapezoid, constant ω) = (1.002, -0.001)
    e1, e2 = 1.5 - 1.002, -0.5 + 0.001
    s1, s2 = -0.2 + 2 * e1, 0.1 + 3 * e2
    a1 = 3 * (s1 / 1.0) + 5 * s1
    a2 = 4 * (s2 / 2.0) + 6 * s2
    x = np.array([e1, e2, 1.0, 0.0])
    sig1 = np.array([math.exp(-np.sum((x - cj) ** 2) / 8) for cj in (-1.0, 0.0, 1.0)])
    expected = M_HAND @ np.array([a1, a2]) + w_expected.T @ sig1
    assert_allclose(tau, expected, rtol=1e-12)


def test_switching_functions() -> None:
    assert switch("sgn", 0.3, 1.0) == 1.0
    assert switch("sgn", -1e-9, 1.0) == -1.0
    assert switch("sgn", 0.0, 1.0) == 0.0
    assert switch("sat", 0.05, 0.1) == pytest.approx(0.5)
    assert switch("sat", -0.3, 0.1) == -1.0
    assert switch("sat", 0.3, 0.1) == 1.0
    assert switch("tanh", 0.05, 0.1) == pytest.approx(math.tanh(0.5))
    with pytest.raises(ValueError):
        switch("bang", 1.0, 1.0)


@pytest.mark.parametrize("kind", ["sgn", "sat", "tanh"])
def test_controller_uses_the_chosen_switching(kind: str) -> None:
    g = SmcGains(Lambda=(2.0, 3.0), gamma=(5.0, 6.0), nu=(3.0, 4.0), switching=kind,
                 phi=(1.0, 2.0))
    tau = PlainSmcController(g, REF, MODEL).update(0.0, MEAS)
    sw = {"sgn": (1.0, -1.0), "sat": (0.8, -0.7), "tanh": (math.tanh(0.8), math.tanh(-0.7))}
    a = np.array([3 * sw[kind][0] + 5 * 0.8, 4 * sw[kind][1] + 6 * (-1.4)])
    assert_allclose(tau, M_HAND @ a, rtol=1e-14)


def test_beta_term_pushes_s_towards_zero() -> None:
    # ṡ = M⁻¹(P − τ + τd) (Eq. 5): extra torque with the sign of s makes ṡ more negative·s.
    base = SmcGains(Lambda=(2.0, 3.0), gamma=(5.0, 6.0), nu=(3.0, 4.0), phi=(1.0, 2.0))
    rob = SmcGains(Lambda=(2.0, 3.0), gamma=(5.0, 6.0), nu=(3.0, 4.0), phi=(1.0, 2.0),
                   eps_N=(1.0, 2.0), tau_dN=(2.0, 3.0))
    t0 = np.array(PlainSmcController(base, REF, MODEL).update(0.0, MEAS))
    c = PlainSmcController(rob, REF, MODEL)
    d = np.array(c.update(0.0, MEAS)) - t0
    # β torque = (ε_N + τ_dN)·sat(s/φ) = (3*0.8, 5*(-0.7)); not multiplied by M
    assert_allclose(d, (2.4, -3.5), rtol=1e-14)
    assert np.all(np.sign(d) == np.sign(c.s))
    # consequence on a unit double integrator q̈ = τ: s = ė + Λe, ė = -q̇ ⇒ ṡ ∝ -τ
    s_dot_change = -d
    assert np.all(s_dot_change * np.array(c.s) < 0)


def test_sigma_modification_shrinks_weights_when_s_is_zero() -> None:
    g = PaperSmcRbfGains(Lambda=(2.0, 3.0), centres=(-1.0, 0.0, 1.0), b=2.0,
                    weight_bound="sigma", kappa=1.0)
    c = PaperSmcRbfController(g, HoldReference(0.0, 0.0), MODEL)
    zero = Meas(0.0, 0.0, 0.0, 0.0)  # e = 0, ω = 0 ⇒ s = 0
    c.update(0.0, zero)
    c.W = np.ones((3, 2))
    c.update(0.01, zero)
    assert_allclose(c.W, np.full((3, 2), 1.0 - 0.01 * 1.0), rtol=1e-15)
    # e-modification leaks with ‖s‖: at s = 0 the weights stay
    ge = PaperSmcRbfGains(centres=(-1.0, 0.0, 1.0), b=2.0, weight_bound="e", kappa=1.0)
    ce = PaperSmcRbfController(ge, HoldReference(0.0, 0.0), MODEL)
    ce.update(0.0, zero)
    ce.W = np.ones((3, 2))
    ce.update(0.01, zero)
    assert_allclose(ce.W, np.ones((3, 2)), rtol=0)


def test_e_modification_by_hand() -> None:
    g = PaperSmcRbfGains(Lambda=(2.0, 3.0), gamma=(5.0, 6.0), nu=(3.0, 4.0), phi=(1.0, 2.0),
                    Gamma=(2.0, 4.0), centres=(-1.0, 0.0, 1.0), b=2.0,
                    weight_bound="e", kappa=0.5)
    c = PaperSmcRbfController(g, REF, MODEL)
    c.update(0.0, MEAS)
    c.W = np.ones((3, 2))  # W at t0 (the state Euler starts from)
    c.update(0.01, MEAS)
    sig0 = np.array([math.exp(-7.5 / 8), math.exp(-1.5 / 8), math.exp(-3.5 / 8)])
    ns = math.hypot(0.8, -1.4)
    w = np.ones((3, 2)) + 0.01 * (np.column_stack([sig0 * 0.8 / 2, sig0 * -1.4 / 4])
                                  - 0.5 * ns * np.ones((3, 2)))
    assert_allclose(c.W, w, rtol=1e-14)


def test_weight_norm_clip() -> None:
    g = PaperSmcRbfGains(centres=(-1.0, 0.0, 1.0), b=2.0, Gamma=(1e-6, 1e-6), w_norm_max=2.0)
    c = PaperSmcRbfController(g, REF, MODEL)
    c.update(0.0, MEAS)
    c.update(0.01, MEAS)
    assert np.linalg.norm(c.W) == pytest.approx(2.0)


def test_plain_smc_is_smc_rbf_with_zero_weights() -> None:
    rng = np.random.default_rng(1)
    common = dict(Lambda=(2.0, 3.0), gamma=(5.0, 6.0), nu=(3.0, 4.0), phi=(1.0, 2.0))
    plain = PlainSmcController(SmcGains(**common), REF, MODEL)
    frozen = PaperSmcRbfController(PaperSmcRbfGains(**common, Gamma=(1e300, 1e300)), REF, MODEL)
    learning = PaperSmcRbfController(PaperSmcRbfGains(**common, Gamma=(0.01, 0.01)), REF, MODEL)
    differs = False
    for k in range(50):
        m = Meas(*rng.normal(size=4))
        tp = plain.update(k * 1e-3, m)
        assert_allclose(tp, frozen.update(k * 1e-3, m), rtol=1e-15)
        # and it is M(ν sw(s) + γ s) by hand
        s = np.array(plain.s)
        sw = np.clip(s / np.array([1.0, 2.0]), -1, 1)
        assert_allclose(tp, M_HAND @ (np.array([3.0, 4.0]) * sw + np.array([5.0, 6.0]) * s),
                        rtol=1e-12)
        differs |= not np.allclose(tp, learning.update(k * 1e-3, m))
    assert np.max(np.abs(frozen.W)) < 1e-290  # Γ⁻¹ = 1e-300: Ŵ stays (numerically) 0
    assert differs  # the network really acts when it learns
    assert not hasattr(plain, "W")


def test_torque_limit_clips_and_counts() -> None:
    g = SmcGains(Lambda=(2.0, 3.0), gamma=(5.0, 6.0), nu=(3.0, 4.0), phi=(1.0, 2.0),
                 tau_max_nm=(50.0, 100.0))
    c = PlainSmcController(g, REF, MODEL)
    assert c.update(0.0, MEAS) == (50.0, -49.6)
    assert c.saturation_count == 1
    c.reset()
    assert c.saturation_count == 0


def test_gravity_feedforward_added_at_encoder_angles() -> None:
    seen = []

    def grav(q: np.ndarray) -> np.ndarray:
        seen.append(np.array(q))
        return np.array([0.0, 7.0 * math.cos(q[1])])

    m = NominalModel(mass_matrix=lambda q: M_HAND, gravity=grav)
    g = SmcGains(Lambda=(2.0, 3.0), gamma=(5.0, 6.0), nu=(3.0, 4.0), phi=(1.0, 2.0),
                 gravity_ff=True)
    assert_allclose(PlainSmcController(g, REF, m).update(0.0, MEAS), (52.8, -49.6 + 7.0))
    assert_allclose(seen[0], (1.0, 0.0))
    with pytest.raises(ValueError, match="controllers.smc.gravity_ff"):
        PlainSmcController(g, REF, MODEL)


def test_paper_literal_first_torque_matches_paper_notes() -> None:
    m1, m2, r1, r2 = 5200.0, 2088.15, 1.05, 5.12

    def mass(q: np.ndarray) -> np.ndarray:
        c2 = math.cos(q[1])
        m11 = 0.5 * m1 * r1**2 + m2 * r1**2 + m2 * r1 * r2 * c2 + m2 * r2**2 * c2**2 / 3
        return np.diag([m11, m2 * r2**2 / 3])

    c = PaperSmcRbfController(PAPER_GAINS["smc_rbf_paper"], StepReference(t_step_s=0.0),
                         NominalModel(mass))
    tau = c.update(0.0, Meas(0.0, 0.0, 0.0, 0.0))
    # M(ν + γΛe): az 34641·(10 + 10·80·0.2) ≈ 5.9 MN·m, el 18247·(10 + 10·80·0.1) ≈ 1.6 MN·m
    assert tau[0] == pytest.approx(5.89e6, rel=2e-3)
    assert tau[1] == pytest.approx(1.642e6, rel=2e-3)


def test_the_paper_network_needs_its_gains() -> None:
    with pytest.raises(TypeError):
        PaperSmcRbfController(SmcGains(), REF, MODEL)
