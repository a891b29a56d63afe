"""The redesigned SMC-RBF (hil/controllers/smc_rbf.py) against values computed by hand.

The relative-rate filter, the scaled input, σ, the normalised update with the learning
rate M(0)·(γ + ν/φ)/T_a, the anti-windup (no weight change while the torque is clipped),
the projection (|w| and |P̂| bounded), the ablation with identical gains, and two closed
loops on a double integrator: a constant torque is learnt by the bias node, a friction
torque on the relative rate by the rate nodes.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from hil.controllers import (
    HoldReference,
    NominalModel,
    PlainSmcController,
    Reference,
    SmcGains,
    SmcRbfController,
    SmcRbfGains,
)
from hil.controllers.smc_rbf import scaled_rate
from tests.controllers.meas import Meas

MODEL = NominalModel(mass_matrix=lambda q: np.diag([10.0, 5.0]))
SMC = dict(Lambda=(2.0, 3.0), gamma=(5.0, 6.0), nu=(3.0, 4.0), switching="sat", phi=(1.0, 2.0))
NET = dict(adapt_time_s=(0.5, 0.25), output_max_nm=(100.0, 50.0), rate_filter_s=0.01,
           rate_scale_rad_s=0.1, centres=(-0.5, 0.5), width=0.5)
GAINS = SmcRbfGains(**SMC, **NET, tau_max_nm=(1000.0, 1000.0))
REF = HoldReference(az_rad=1.5, el_rad=-0.5)
MEAS0 = Meas(1.0, 0.0, 0.2, -0.1)
MEAS1 = Meas(1.002, -0.001, 0.2, -0.1)
E = math.exp


def sigma(x: float) -> np.ndarray:
    """Bias node, then the nodes at −0.5 and +0.5 with b = 0.5 (2b² = 0.5)."""
    return np.array([1.0, E(-(x + 0.5) ** 2 / 0.5), E(-(x - 0.5) ** 2 / 0.5)])


def test_learning_rate_is_sized_on_the_loop() -> None:
    c = SmcRbfController(GAINS, REF, MODEL)
    # g = M_ii(0)·(γ + ν/φ)/T_a: az 10·(5 + 3/1)/0.5, el 5·(6 + 4/2)/0.25
    assert [n.gain for n in c.networks] == [160.0, 160.0]
    assert [n.p_max for n in c.networks] == [100.0, 50.0]


def test_first_tick_by_hand() -> None:
    c = SmcRbfController(GAINS, REF, MODEL)
    tau = c.update(0.0, MEAS0)
    # e = (0.5, −0.5), s = (−0.2 + 2·0.5, 0.1 − 3·0.5) = (0.8, −1.4), sat = (0.8, −0.7);
    # no rate yet (v̂ = 0 ⇒ x = 0), weights 0: τ = M(ν sat + γ s)
    assert_allclose(c.s, (0.8, -1.4), rtol=1e-14)
    assert c.rate_hat_rad_s == (0.0, 0.0)
    assert_allclose(tau, (10 * (3 * 0.8 + 5 * 0.8), 5 * (4 * -0.7 + 6 * -1.4)), rtol=1e-14)
    assert_allclose(c.networks[0].sig, sigma(0.0), rtol=1e-15)


def test_second_tick_rate_update_and_output_by_hand() -> None:
    c = SmcRbfController(GAINS, REF, MODEL)
    c.update(0.0, MEAS0)
    tau = c.update(0.01, MEAS1)
    # v̂ = (T_v·0 + Δq)/(T_v + dt) = 0.002/0.02 = 0.1 and −0.001/0.02 = −0.05
    assert_allclose(c.rate_hat_rad_s, (0.1, -0.05), rtol=1e-12)
    x1, x2 = 0.1 / (0.1 + 0.1), -0.05 / (0.05 + 0.1)
    assert scaled_rate(0.1, 0.1) == pytest.approx(0.5) and x1 == 0.5
    # update with tick 0's σ(0) and s: w = dt·g·s·σ/S, S = Σσ² = 1 + 2e^{-1}
    s0 = sigma(0.0)
    norm = float(s0 @ s0)
    assert norm == pytest.approx(1 + 2 * E(-1.0))
    w1 = 0.01 * 160.0 * 0.8 * s0 / norm
    w2 = 0.01 * 160.0 * -1.4 * s0 / norm
    assert_allclose(c.networks[0].w, w1, rtol=1e-14)
    assert_allclose(c.networks[1].w, w2, rtol=1e-14)
    p1, p2 = float(w1 @ sigma(x1)), float(w2 @ sigma(x2))
    assert_allclose(c.p_hat_nm, (p1, p2), rtol=1e-13)
    # θ̂ = q0 + dt·ω (trapezoid, constant ω) = (1.002, −0.001)
    e1, e2 = 1.5 - 1.002, -0.5 + 0.001
    s1, s2 = -0.2 + 2 * e1, 0.1 + 3 * e2
    expected = (10 * (3 * s1 + 5 * s1) + p1, 5 * (4 * (s2 / 2) + 6 * s2) + p2)
    assert_allclose(tau, expected, rtol=1e-12)


class Phases(Reference):
    """0 until 0.1 s, (1.5, −0.5) rad until 0.3 s, then (0.05, 0) rad."""

    def reference(self, t_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        qd = (0.0, 0.0) if t_s < 0.1 else ((1.5, -0.5) if t_s < 0.3 else (0.05, 0.0))
        return np.array(qd), np.zeros(2), np.zeros(2)


def test_no_weight_change_while_the_torque_is_clipped() -> None:
    """Anti-windup. The gun sits still at 0 (θ̂ = 0, ω = 0), so s = Λ·qd:
    until 0.1 s s = 0 (updates run, change nothing); from 0.1 s to 0.3 s s1 = 3 rad/s and
    τ1 = 10·(3·1 + 5·3) = 180 N·m > 10 N·m: clipped every tick, while el (s2 = −1.5, limit
    1000 N·m) learns; from 0.3 s s1 = 0.1, τ1 = 10·(3·0.1 + 5·0.1) = 8 N·m: learning resumes."""
    g = SmcRbfGains(**SMC, **NET, tau_max_nm=(10.0, 1000.0))
    c = SmcRbfController(g, Phases(), MODEL)
    az, el = c.networks
    still = Meas(0.0, 0.0, 0.0, 0.0)
    for k in range(100):
        c.update(k * 1e-3, still)
    assert az.updates == 99 and az.w == [0.0, 0.0, 0.0]  # s = 0: nothing to learn
    for k in range(100, 300):
        tau = c.update(k * 1e-3, still)
        assert tau[0] == 10.0  # clipped by Controller.update
        assert az.w == [0.0, 0.0, 0.0]  # no weight change while clipped
    # tick 100 still used tick 99 (unclipped, s = 0); none of ticks 101-299 updated
    assert az.updates == 100 and az.frozen_ticks == 200
    assert c.saturation_count == 200
    assert el.updates == 299 and all(w < 0.0 for w in el.w)  # s2 < 0: el learns downwards
    c.update(0.300, still)  # tick 299 was clipped: no update yet
    assert az.updates == 100 and az.w == [0.0, 0.0, 0.0]
    c.update(0.301, still)  # tick 300: τ1 = 8 N·m, s1 = 0.1 > 0
    assert az.updates == 101
    s0 = sigma(0.0)
    assert_allclose(az.w, 1e-3 * 160.0 * 0.1 * s0 / float(s0 @ s0), rtol=1e-12)


def test_projection_bounds_every_weight_and_the_output() -> None:
    """A learning rate ~1e6 times too high: the box and the output bound hold exactly."""
    g = SmcRbfGains(**SMC, **{**NET, "adapt_time_s": (1e-6, 1e-6)}, tau_max_nm=(1e9, 1e9))
    c = SmcRbfController(g, REF, MODEL)
    c.update(0.0, MEAS0)
    c.update(0.01, MEAS1)
    az, el = c.networks
    # tick 0's σ(0) has all three nodes > 0: every weight hits its bound
    assert az.w == [100.0, 100.0, 100.0] and el.w == [-50.0, -50.0, -50.0]
    # P_raw = 100·(1 + σ1 + σ2) > 100: the output is the bound, and s1 > 0 would push it
    # further, so the next tick does not learn (s2 < 0 likewise at −50)
    assert az.p_raw == pytest.approx(100.0 * float(sigma(0.5).sum()))
    assert c.p_hat_nm == (100.0, -50.0)
    assert az.frozen and el.frozen
    for k in range(2, 50):
        c.update(k * 0.01, MEAS1)
        assert max(abs(w) for w in az.w) <= 100.0 and max(abs(w) for w in el.w) <= 50.0
        assert abs(c.p_hat_nm[0]) <= 100.0 and abs(c.p_hat_nm[1]) <= 50.0


def test_network_off_is_plain_smc_with_identical_gains() -> None:
    rng = np.random.default_rng(3)
    off = SmcRbfController(GAINS, REF, MODEL, use_network=False)
    plain = PlainSmcController(SmcGains(**SMC, tau_max_nm=(1000.0, 1000.0)), REF, MODEL)
    on = SmcRbfController(GAINS, REF, MODEL)
    differs = False
    for k in range(100):
        m = Meas(*rng.normal(scale=0.1, size=4))
        t_off = off.update(k * 1e-3, m)
        assert t_off == plain.update(k * 1e-3, m)
        differs |= t_off != on.update(k * 1e-3, m)
    assert differs
    assert all(n.w == [0.0, 0.0, 0.0] for n in off.networks)


def test_reset_forgets_weights_and_rates() -> None:
    c = SmcRbfController(GAINS, REF, MODEL)
    c.update(0.0, MEAS0)
    c.update(0.01, MEAS1)
    c.reset()
    assert c.rate_hat_rad_s == (0.0, 0.0) and c.p_hat_nm == (0.0, 0.0)
    assert all(n.w == [0.0, 0.0, 0.0] and n.updates == 0 for n in c.networks)
    assert c.update(0.0, MEAS0) == SmcRbfController(GAINS, REF, MODEL).update(0.0, MEAS0)


# --------------------------------------------------------------------------- closed loops
J = 100.0
DT = 1e-3
CLOSED = SmcRbfGains(Lambda=(10.0, 10.0), gamma=(20.0, 20.0), nu=(0.0, 0.0), switching="sat",
                     phi=(1.0, 1.0), adapt_time_s=(0.2, 0.2), tau_max_nm=(2000.0, 2000.0),
                     rate_filter_s=0.005)


def run(ctrl, t_end_s: float, disturbance) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """J θ̈ = τ − d(hull rate, relative rate), exact ZOH integration; hull yaws as ±0.05 rad/s
    at 0.5 Hz (relative rate −ḣ when stabilised). Returns t, θ (az) and the truth d."""
    n = int(round(t_end_s / DT))
    th, om, hull = 0.0, 0.0, 0.0
    ts = np.arange(n) * DT
    out, dist = np.zeros(n), np.zeros(n)
    for k, t in enumerate(ts):
        dh = 0.05 * math.sin(math.pi * t)
        tau = ctrl.update(float(t), Meas(th - hull, 0.0, om, 0.0))[0]
        d = disturbance(om - dh)
        acc = (tau - d) / J
        th += om * DT + 0.5 * acc * DT * DT
        om += acc * DT
        hull += dh * DT
        out[k], dist[k] = th, d
    return ts, out, dist


@pytest.mark.parametrize("network", [False, True])
def test_a_constant_torque_is_learnt_by_the_bias_node(network: bool) -> None:
    c = SmcRbfController(CLOSED, HoldReference(), NominalModel(lambda q: J * np.eye(2)), DT,
                         use_network=network)
    ts, th, _ = run(c, 4.0, lambda v: 300.0)
    late = np.abs(th[ts > 3.0]).mean()
    # without the network the error is d/Kp = 300/(J·γ·Λ) = 0.015 rad; the bias node
    # (integral time 0.2 s) removes it
    # (within a few %: the rate nodes share the constant and the hull sweeps x through them)
    if network:
        assert late < 0.05 * 0.015
        assert c.p_hat_nm[0] == pytest.approx(300.0, rel=0.03)
    else:
        assert late == pytest.approx(300.0 / (J * 20.0 * 10.0), rel=0.05)


def test_friction_on_the_relative_rate_is_learnt_by_the_rate_nodes() -> None:
    def friction(v: float) -> float:
        return 200.0 * math.tanh(v / 1e-3)

    model = NominalModel(lambda q: J * np.eye(2))
    on = SmcRbfController(CLOSED, HoldReference(), model, DT)
    off = SmcRbfController(CLOSED, HoldReference(), model, DT, use_network=False)
    p_hat = []

    class Spy(SmcRbfController):
        def update(self, t_s, meas):  # type: ignore[override]
            out = super().update(t_s, meas)
            p_hat.append(self.p_hat_nm[0])
            return out

    spy = Spy(CLOSED, HoldReference(), model, DT)
    ts, th_on, d = run(spy, 12.0, friction)
    _, th_off, _ = run(off, 12.0, friction)
    _, th_on2, _ = run(on, 12.0, friction)
    np.testing.assert_array_equal(th_on, th_on2)  # the spy does not change the run
    late = ts > 8.0
    mu_on, mu_off = np.abs(th_on[late]).mean(), np.abs(th_off[late]).mean()
    assert mu_on < 0.3 * mu_off  # the friction's sign changes are compensated, not integrated
    corr = np.corrcoef(np.array(p_hat)[late], d[late])[0, 1]
    assert corr > 0.9
