"""The extended-state observer (hil/controllers/eso.py) against independent derivations.

The plant of these tests is one rigid axis, J·θ̈ = τ + d, integrated exactly over each tick
(τ held, d given as a function of time and integrated with a fine sub-step), measured by an
ideal encoder and gyro on a still hull: the ESO's own model, so every residual is the
observer's, not the plant's.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pytest
from numpy.testing import assert_allclose

from hil.controllers import NominalModel
from hil.controllers.eso import DisturbanceObserver, eso_gains
from tests.controllers.meas import Meas

J_KG_M2 = (30000.0, 20000.0)
DT_S = 1e-3


def _model() -> NominalModel:
    m = np.diag(J_KG_M2)
    return NominalModel(mass_matrix=lambda q: m)


def run_axis(omega_o: float, d_nm: Callable[[float], float], tau_nm: Callable[[int], float],
             n: int, lag_s: float = 0.0, plant_delay_ticks: int = 0) -> np.ndarray:
    """d̂_el (N·m) at each tick of ``n``, the torque ``tau_nm(k)`` sent at tick k and held
    over [k, k+1] (hil/loop/closed_loop.py's timing; ``plant_delay_ticks`` more ticks if
    given); sub-stepped plant (100 per tick)."""
    obs = DisturbanceObserver(_model(), DT_S, (omega_o, omega_o), lag_s)
    j = J_KG_M2[1]
    th, om, t = 0.0, 0.0, 0.0
    applied = 0.0
    sub = 100
    h = DT_S / sub
    out = np.empty(n)
    for k in range(n):
        t = k * DT_S
        out[k] = obs.observe(t, Meas(0.0, th, 0.0, om))[1]
        obs.sent(0.0, tau_nm(k), False)
        u = tau_nm(k - plant_delay_ticks) if k >= plant_delay_ticks else 0.0
        for i in range(sub):  # semi-implicit fine integration of the true axis
            ts = t + (i + 0.5) * h
            if lag_s > 0.0:
                applied = u + (applied - u) * math.exp(-h / lag_s)
            else:
                applied = u
            acc = (applied + d_nm(ts)) / j
            th += h * om + 0.5 * h * h * acc
            om += h * acc
    return out


@pytest.mark.parametrize("omega_o", [20.0, 100.0, 400.0])
@pytest.mark.parametrize("dt_s", [1e-3, 5e-3])
def test_poles_are_at_exp_minus_omega_o_dt(omega_o: float, dt_s: float) -> None:
    """The error dynamics (I − L·H)·Φ of the current estimator have the characteristic
    polynomial (z − β)³, β = exp(−ω_o·dt): Gao's (s + ω_o)³ mapped by z = e^(s·dt)."""
    beta = math.exp(-omega_o * dt_s)
    gains = np.array(eso_gains(beta, dt_s))
    phi = np.array([[1.0, dt_s, 0.5 * dt_s * dt_s], [0.0, 1.0, dt_s], [0.0, 0.0, 1.0]])
    err = (np.eye(3) - np.outer(gains, [1.0, 0.0, 0.0])) @ phi
    assert_allclose(np.poly(err), np.poly([beta, beta, beta]), atol=1e-12)


def test_constant_disturbance_converges_as_the_triple_pole_says() -> None:
    """A step of d at t = 0: the continuous ESO's error of the extended state is
    e3(t) = d·e^(−ω_o t)·(1 + ω_o t + (ω_o t)²/2) (the (3,3) cofactor of sI − A + L·H over
    (s + ω_o)³). The discrete observer follows it to O(ω_o·dt)."""
    omega_o, d = 50.0, 3000.0
    n = 600
    est = run_axis(omega_o, lambda t: d, lambda k: 1000.0 * math.sin(0.01 * k), n)
    t = np.arange(n) * DT_S
    wt = omega_o * t
    expected = d * (1.0 - np.exp(-wt) * (1.0 + wt + 0.5 * wt * wt))
    assert np.max(np.abs(est - expected)) < 0.06 * d
    assert abs(est[-1] - d) < 1e-3 * d  # ω_o·t = 30: converged
    assert abs(est[int(1.0 / omega_o / DT_S)] - d) > 0.8 * d  # not faster than ω_o allows


@pytest.mark.parametrize("omega_o", [60.0, 200.0])
def test_sinusoidal_disturbance_error_is_the_bandwidth_bound(omega_o: float) -> None:
    """d = D·sin Ωt: the steady-state error amplitude is |G_e(jΩ)|·D with
    G_e(s) = s·(s² + 3ω_o s + 3ω_o²)/(s + ω_o)³ (error of the extended state, continuous
    ESO); the discrete one within 15 %, and the estimate tracks to better than 3Ω/ω_o."""
    big_d, w = 2000.0, 2 * math.pi * 2.0
    n = 3000
    est = run_axis(omega_o, lambda t: big_d * math.sin(w * t), lambda k: 0.0, n)
    t = np.arange(n) * DT_S
    err = est - big_d * np.sin(w * t)
    amp = np.max(np.abs(err[n // 2:]))
    s = 1j * w
    ge = abs(s * (s * s + 3 * omega_o * s + 3 * omega_o ** 2) / (s + omega_o) ** 3)
    assert amp == pytest.approx(ge * big_d, rel=0.15)
    assert amp < 3.0 * w / omega_o * big_d


@pytest.mark.parametrize("lag_s", [0.0, 1.5e-3])
def test_no_estimate_on_a_clean_nominal_plant(lag_s: float) -> None:
    """No disturbance, a torque that changes every tick: the estimate stays near 0 only
    if the observer uses the command sent at the previous tick (the one that acted) and
    the drive's lag; with either wrong it would read the torque's change as disturbance."""
    rng = np.random.default_rng(3)
    u = rng.uniform(-20000.0, 20000.0, 800)
    est = run_axis(150.0, lambda t: 0.0, lambda k: float(u[k]), 800, lag_s)
    # exact without a lag; with one, the lag's shape within a tick (the observer uses its
    # mean) leaves ~1e-4 of the torque scale
    assert np.max(np.abs(est)) < (1e-6 if lag_s == 0.0 else 2e-4) * 20000.0


def test_a_wrong_timing_would_be_seen() -> None:
    """The same clean plant, but holding each command one tick longer than the observer
    assumes: the estimate is then far from 0 (so the test above can fail)."""
    rng = np.random.default_rng(3)
    u = rng.uniform(-20000.0, 20000.0, 800)
    est = run_axis(150.0, lambda t: 0.0, lambda k: float(u[k]), 800, plant_delay_ticks=1)
    assert np.max(np.abs(est)) > 1e-2 * 20000.0


def test_disturbance_state_is_frozen_while_clipped() -> None:
    """A tick whose command was clipped does not correct the disturbance state."""
    obs = DisturbanceObserver(_model(), DT_S, (100.0, 100.0), 0.0)
    obs.observe(0.0, Meas(0.0, 0.0, 0.0, 0.0))
    obs.sent(0.0, 0.0, True)
    d = obs.observe(DT_S, Meas(0.0, 1e-4, 0.0, 0.2))
    assert d == (0.0, 0.0) and obs.frozen_ticks == 1
    obs.sent(0.0, 0.0, False)
    d = obs.observe(2 * DT_S, Meas(0.0, 3e-4, 0.0, 0.2))
    assert d[1] > 0.0 and obs.frozen_ticks == 1


def test_a_new_run_resets_it() -> None:
    """Time going back (the same controller run again) starts from rest."""
    a = DisturbanceObserver(_model(), DT_S, (100.0, 100.0), 0.0)
    for k in range(50):
        a.observe(k * DT_S, Meas(0.0, 1e-6 * k * k, 0.0, 2e-3 * k))
        a.sent(0.0, 0.0, False)
    d_first = a.observe(0.0, Meas(0.0, 0.0, 0.0, 0.0))
    assert d_first == (0.0, 0.0)
