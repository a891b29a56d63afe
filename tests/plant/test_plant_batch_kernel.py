"""The fused batch kernel (plant.batch.kernel.Rk4Kernel) equals the scalar formula it copies
(plant.dynamics.derivative / rk4_step) on random states, hull inputs and parameters; the
functions BatchPlant shares with Plant give on arrays what they give on floats."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from plant import BENCH, PAPER, params_from_dict
from plant.actuators import az_demand, el_demand, lag_decay, lag_stages, limit, torque_arm_sc
from plant.batch import Rk4Kernel, spread_params
from plant.dynamics import (
    Coefficients,
    coefficients,
    derivative,
    end_stop,
    flags,
    mass_entries,
    mass_entries_cos,
    mass_matrix,
    mass_slope,
    rk4_step,
)
from plant.sensors import quantise

N = 9
VARIANTS = {
    "bench": BENCH,  # linkage, lag, friction, rotor inertia, spring equilibrator
    "paper": PAPER,  # ideal drive, no friction, no equilibrator
    "backlash": params_from_dict({"actuator": {"az": {"backlash": {"enabled": True}}}}),
    "mass-equilibrator": params_from_dict({"equilibrator": {"kind": "mass",
                                                            "unbalance": 0.1}}),
    "no-equilibrator-disturbed": params_from_dict({"equilibrator": {"enabled": False},
                                                   "disturbance": {"tau_az_nm": 150.0,
                                                                   "tau_el_nm": -80.0}}),
}


def _setup(base, seed):
    plist = spread_params(base, N, rel=0.3, seed=seed)
    ks = [coefficients(p) for p in plist]
    k = Coefficients(*(np.array(col, dtype=float) for col in zip(*ks, strict=True)))
    fl = flags(base)
    return ks, fl, Rk4Kernel(k, fl)


def _random_state(rng, kern, ks):
    """A stacked state: q1, q2 (inside and beyond the travel), rates from tiny (friction's
    smoothing band) to large, and a motor side across the backlash gap."""
    m = kern.m
    Y = np.empty((kern.rows, N))
    Y[0] = rng.uniform(-1.0, 1.0, N)
    Y[1] = rng.uniform(-0.3, 0.5, N)
    Y[m] = rng.normal(0.0, 0.3, N) * rng.choice([1e-3, 1.0], N)
    Y[m + 1] = rng.normal(0.0, 0.3, N) * rng.choice([1e-3, 1.0], N)
    if m == 3:
        alpha = np.array([k.alpha for k in ks])
        Y[2] = Y[0] + rng.uniform(-3.0, 3.0, N) * alpha
        Y[5] = Y[3] + rng.normal(0.0, 0.05, N)
    return Y


def _random_hull(rng, per_plant):
    scale = np.array([0.05, 0.1, 2.0, 0.05, 0.1, 2.0, 3.0])
    if per_plant:
        return rng.normal(0.0, 1.0, (7, N)) * scale[:, None]
    return tuple(float(x) for x in rng.normal(0.0, 1.0, 7) * scale)


def _hull_of(H, j):
    return tuple(float(x) for x in (H[:, j] if isinstance(H, np.ndarray) else H))


@pytest.mark.parametrize("per_plant", [False, True], ids=["shared-hull", "own-hull"])
@pytest.mark.parametrize("name", list(VARIANTS))
def test_kernel_derivative_equals_derivative(name, per_plant):
    rng = np.random.default_rng(1)
    ks, fl, kern = _setup(VARIANTS[name], seed=5)
    m = kern.m
    for _ in range(5):
        Y = _random_state(rng, kern, ks)
        tm1, tm2 = rng.normal(0.0, 80.0, N), rng.normal(0.0, 80.0, N)
        H = _random_hull(rng, per_plant)
        K = kern.derivative(Y, tm1, tm2, H)
        assert_allclose(K[:m], Y[m:], rtol=0, atol=0)
        for j in range(N):
            h = _hull_of(H, j)
            qm_j, wm_j = (Y[2, j], Y[5, j]) if m == 3 else (Y[0, j], Y[2, j])
            ref = derivative(math, ks[j], fl, Y[1, j], Y[m, j], Y[m + 1, j], wm_j,
                             qm_j - Y[0, j], tm1[j], tm2[j], h[1], h[2], h[3], h[4], h[5], h[6])
            got = K[m:, j]
            for a, b in zip(got, ref, strict=False):  # a1, a2 (and am with backlash)
                assert_allclose(a, b, rtol=1e-11, atol=1e-12 * (1.0 + abs(b)))


@pytest.mark.parametrize("per_plant", [False, True], ids=["shared-hull", "own-hull"])
@pytest.mark.parametrize("h", [1e-3, 5e-3])
@pytest.mark.parametrize("name", list(VARIANTS))
def test_kernel_step_equals_rk4_step(name, h, per_plant):
    """One RK4 step from random states, with distinct lagged motor torques at the three
    stage times (what the current-loop lag gives) and distinct hull inputs."""
    rng = np.random.default_rng(2)
    ks, fl, kern = _setup(VARIANTS[name], seed=6)
    m = kern.m
    for _ in range(5):
        Y0 = _random_state(rng, kern, ks)
        tm1 = tuple(rng.normal(0.0, 80.0, N) for _ in range(3))
        tm2 = tuple(rng.normal(0.0, 80.0, N) for _ in range(3))
        Hs = [_random_hull(rng, per_plant) for _ in range(3)]
        P = [kern.hull_terms(H) for H in Hs]
        Y = kern.step(h, Y0, kern.geometry(Y0[1]), tm1, tm2, *P)
        assert Y is not Y0 and Y.shape == Y0.shape
        for j in range(N):
            qm, wm = (Y0[2, j], Y0[5, j]) if m == 3 else (Y0[0, j], Y0[2, j])
            ref = rk4_step(math, ks[j], fl, h, Y0[0, j], Y0[1, j], Y0[m, j], Y0[m + 1, j],
                           qm, wm, *[(tm1[s][j], tm2[s][j]) for s in range(3)],
                           *[_hull_of(H, j) for H in Hs])
            q1, q2, w1, w2, qm_n, wm_n = ref
            got = {"q1": Y[0, j], "q2": Y[1, j], "w1": Y[m, j], "w2": Y[m + 1, j]}
            want = {"q1": q1, "q2": q2, "w1": w1, "w2": w2}
            if m == 3:
                got.update(qm=Y[2, j], wm=Y[5, j])
                want.update(qm=qm_n, wm=wm_n)
            for key, b in want.items():
                assert_allclose(got[key], b, rtol=1e-12, atol=1e-13, err_msg=f"{key}[{j}]")


@pytest.mark.parametrize("name", ["bench", "paper"])
def test_kernel_geometry_equals_shared_functions(name):
    """The in-place M(q), slope and torque arm of Rk4Kernel.geometry are the public ones."""
    rng = np.random.default_rng(3)
    ks, fl, kern = _setup(VARIANTS[name], seed=7)
    q2 = rng.uniform(-0.3, 0.5, N)
    geo = kern.geometry(q2)
    for j in range(N):
        s, c = math.sin(q2[j]), math.cos(q2[j])
        m11, m12, m21, m22 = mass_entries_cos(c, ks[j])
        assert_allclose(geo.m11[j], m11, rtol=1e-14)
        assert_allclose(geo.dm[j], mass_slope(s, c, ks[j]), rtol=1e-13, atol=1e-9)
        if fl.linkage:
            k = ks[j]
            r, dr = torque_arm_sc(math, s, c, k.la, k.lb, k.sphi0, k.cphi0)
            assert_allclose([geo.r[j], geo.rr[j], geo.dr[j]], [r, r * r, dr], rtol=1e-13)
        else:
            assert geo.r is None


def test_mass_entries_are_eq1_and_cheap_floats():
    """mass_entries (the controller's per-tick M(q)) against Eq. 1 written from the bodies."""
    b = BENCH.body
    k = coefficients(BENCH)
    for q2 in (-0.15, 0.0, 0.2, 0.35):
        got = mass_entries(q2, k)
        assert all(type(x) is float for x in got)
        m11 = (0.5 * b.m1_kg * b.r1_m**2 + b.m2_kg * b.r1_m**2
               + b.m2_kg * b.r1_m * b.r2_m * math.cos(q2)
               + b.m2_kg * b.r2_m**2 * math.cos(q2) ** 2 / 3.0)
        assert_allclose(got, [m11, 0.0, 0.0, b.m2_kg * b.r2_m**2 / 3.0], rtol=1e-14)
        assert_allclose(mass_matrix([0.3, q2], BENCH), np.reshape(got, (2, 2)), rtol=0)


def test_shared_functions_give_on_arrays_what_they_give_on_floats():
    rng = np.random.default_rng(4)
    n = 400
    x = rng.normal(0.0, 1.0, n) * rng.choice([0.5, 2.0, 50.0], n)
    bound = rng.uniform(0.5, 3.0, n)
    cl, sat = limit(np, x, bound)
    for j in range(n):
        assert (cl[j], sat[j]) == limit(math, float(x[j]), float(bound[j]))
    # demands, with per-plant limits, arm and the ideal drive
    tau = rng.normal(0.0, 4e4, n)
    r = rng.uniform(0.45, 0.55, n)
    u1, s1 = az_demand(np, tau, 450.0, 110.0)
    u2, s2 = el_demand(np, tau, r, 565.0, 8e4 * bound / 2.0, 150.0)
    u3, s3 = el_demand(np, tau, None, 0.9, math.inf, bound * 1e4)
    for j in range(n):
        t = float(tau[j])
        assert (u1[j], s1[j]) == az_demand(math, t, 450.0, 110.0)
        assert (u2[j], s2[j]) == el_demand(math, t, float(r[j]), 565.0,
                                           8e4 * float(bound[j]) / 2.0, 150.0)
        assert (u3[j], s3[j]) == el_demand(math, t, None, 0.9, math.inf, float(bound[j]) * 1e4)
    assert s1.any() and not s1.all() and s2.any() and s3.any()
    # lag: per-plant lags, some zero
    lag = rng.choice([0.0, 1.5e-3, 4e-3], n)
    dh = np.array([lag_decay(5e-4, a) for a in lag])
    df = np.array([lag_decay(1e-3, a) for a in lag])
    tm, dem = rng.normal(0.0, 50.0, n), rng.normal(0.0, 50.0, n)
    got = lag_stages(np, tm, dem, dh, df)
    for j in range(n):
        want = lag_stages(math, float(tm[j]), float(dem[j]), float(dh[j]), float(df[j]))
        assert tuple(g[j] for g in got) == want
    # end stops, per-plant travel
    q, w = rng.uniform(-0.3, 0.5, n), rng.normal(0.0, 1.0, n)
    lo, hi = rng.uniform(-0.2, -0.1, n), rng.uniform(0.2, 0.4, n)
    qs, ws, stop = end_stop(np, q, w, lo, hi)
    for j in range(n):
        assert (qs[j], ws[j], stop[j]) == end_stop(math, float(q[j]), float(w[j]),
                                                   float(lo[j]), float(hi[j]))
    assert stop.any() and not stop.all()
    inside = np.clip(q, lo, hi)
    qi, wi, si = end_stop(np, inside, w, lo, hi)
    assert qi is inside and wi is w and not si.any()
    # encoders: one LSB, per-plant LSBs with ideal ones, ideal
    lsb = rng.choice([0.0, 2 * math.pi / 2**20, 2 * math.pi / 2**12], n)
    for one in (2 * math.pi / 2**16, 0.0):
        got = quantise(np, q, one)
        assert all(got[j] == quantise(math, float(q[j]), one) for j in range(n))
    got = quantise(np, q, lsb)
    assert all(got[j] == quantise(math, float(q[j]), float(lsb[j])) for j in range(n))
