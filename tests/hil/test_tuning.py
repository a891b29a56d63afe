"""tools/tune.py: the cost ranks what it should, and the optimizer is deterministic."""

from __future__ import annotations

import importlib.util
import math
import sys
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]


def load_tune():
    spec = importlib.util.spec_from_file_location("tune", REPO / "tools" / "tune.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules["tune"] = mod  # dataclasses look their module up there
    spec.loader.exec_module(mod)
    return mod


tune = load_tune()
CS = tune.CostSettings()
LIM = (49_500.0, 41_500.0)


def synthetic(kind: str, duration_s: float, step: bool, tau_nm: float = 1e4) -> object:
    """A hand-made run: 'settle' (error decays with a 0.2 s time constant after the step),
    'stuck' (the gun never moves), 'diverge' (error grows until it passes 1 rad)."""
    t = np.arange(0.0, duration_s, 1e-3)
    st = np.array([0.2, 0.1]) if step else np.array([1e-3, 1e-3])
    after = np.clip(t - (2.0 if step else 0.0), 0.0, None)
    if kind == "settle":
        e = st[None, :] * np.exp(-after / 0.2)[:, None] * (after > 0)[:, None]
    elif kind == "stuck":
        e = st[None, :] * (after > 0)[:, None] * np.ones((len(t), 2))
    else:
        e = st[None, :] * np.exp(after / 0.3)[:, None]
    completed = True
    if kind == "diverge":
        over = np.nonzero(np.abs(e).max(axis=1) >= 1.0)[0]
        completed = len(over) == 0
        if not completed:
            t, e = t[: over[0] + 1], e[: over[0] + 1]
    u = np.full((len(t), 2), tau_nm)
    return tune.Run(t, e, u, completed, 0)


def cost(kind_step: str, kind_road: str = "settle", road_tau: np.ndarray | None = None):
    s = synthetic(kind_step, CS.step_duration_s, True)
    roads = [synthetic(kind_road, CS.road_duration_s, False) for _ in CS.road_cases]
    if road_tau is not None:
        for r in roads:
            r.tau_cmd_nm = road_tau
    return tune.cost_from_runs(s, roads, LIM, CS)


def test_diverging_costs_more_than_not_settling_costs_more_than_settling():
    settle = cost("settle")["J"]
    stuck = cost("stuck")["J"]
    diverge = cost("diverge")["J"]
    assert settle < stuck < diverge
    assert cost("settle", "diverge")["J"] > stuck  # a diverging road run is no better
    assert diverge >= tune.DIVERGED_COST


def test_itae_is_normalised_by_the_step():
    # ITAE of step·exp(−t/τ) is step·τ², so the normalised term is τ² = 0.04 s² per axis
    p = cost("settle")
    assert p["itae_az"] == pytest.approx(0.04, rel=0.02)
    assert p["itae_el"] == pytest.approx(0.04, rel=0.02)


def test_torque_chatter_is_penalised():
    n = int(round(CS.road_duration_s / 1e-3))
    smooth = np.full((n, 2), 1e4)
    buzz = smooth * np.where(np.arange(n) % 2 == 0, 1.0, -1.0)[:, None]
    assert cost("settle", road_tau=buzz)["J"] > cost("settle", road_tau=smooth)["J"] + 1.0


def test_a_real_diverging_run_costs_more_than_the_committed_gains():
    obj = tune.Objective("pid", cs=tune.CostSettings(step_duration_s=3.0, road_duration_s=0.5,
                                                     road_window_s=(0.0, 0.5)))
    good = obj.evaluate_gains(obj.preset().controllers["pid"])
    # paper's PID gains, unlimited torque: ~700x too weak, the gun falls onto its stop
    bad = obj.evaluate_gains({"Kp": [1200, 900], "Ki": [800, 600], "Kd": [35, 17]})
    assert bad["diverged"] == 1.0 and good["diverged"] == 0.0
    assert bad["J"] > good["J"]


def test_search_spaces_cover_the_brief():
    names = {c: {n for n, _, _, _ in tune.SPACES[c]} for c in tune.TUNED}
    smc = {"Lambda", "gamma", "nu", "phi"}
    assert names["smc_rbf_paper"] == smc | {"Gamma", "kappa"}
    assert names["smc_rbf"] == smc | {"adapt_time_s"}
    assert names["pid"] == {"Kp_Kd", "Kd_M", "Ti"}
    gamma = [(lo, hi) for n, _, lo, hi in tune.SPACES["smc_rbf_paper"] if n == "Gamma"]
    assert all(lo <= -6 and hi >= 2 for lo, hi in gamma)  # learning rate up to 1e6, down to 1e-2
    # real integral action for both: the PID's Ti and the network's T_a over the same box
    ti = {(lo, hi) for n, _, lo, hi in tune.SPACES["pid"] if n == "Ti"}
    ta = {(lo, hi) for n, _, lo, hi in tune.SPACES["smc_rbf"] if n == "adapt_time_s"}
    assert ti == ta and len(ti) == 1
    (lo, hi), = ti
    assert 10**lo == pytest.approx(0.03, rel=0.06) and 10**hi == pytest.approx(3.0, rel=0.06)
    # the PID's Kp/Kd and Kd/M span the SMC's Λ and γ boxes (its PD inside the boundary layer)
    box = {c: {n: (lo, hi) for n, ax, lo, hi in tune.SPACES[c] if ax == 0} for c in tune.TUNED}
    assert box["pid"]["Kp_Kd"] == box["smc_rbf"]["Lambda"]
    assert box["pid"]["Kd_M"] == box["smc_rbf"]["gamma"]


def test_gains_from_vector_sets_the_same_limits_for_everyone():
    from hil.controllers import gains_from_dict

    for c in tune.TUNED:
        x = np.array([0.5 * (lo + hi) for _, _, lo, hi in tune.SPACES[c]])
        g = tune.gains_from_vector(c, x, LIM)
        assert g["tau_max_nm"] == list(LIM)
        gains_from_dict(c, g)  # validates
    # (Kp/Kd, Kd/M, Ti) per axis -> Kd = M·(Kd/M), Kp = Kd·(Kp/Kd), Ki = Kp/Ti
    pid = tune.gains_from_vector("pid", np.log10([5.0, 20.0, 0.5, 10.0, 40.0, 0.2]), LIM,
                                 (1000.0, 500.0))
    np.testing.assert_allclose(pid["Kd"], [2e4, 2e4])
    np.testing.assert_allclose(pid["Kp"], [1e5, 2e5])
    np.testing.assert_allclose(pid["Ki"], [2e5, 1e6])
    rbf = tune.gains_from_vector("smc_rbf", np.zeros(10), LIM)
    # the network's output bound is the PID's integral clamp: 0.3·tau_max
    assert rbf["output_max_nm"] == pid["integral_max_nm"] == [0.3 * LIM[0], 0.3 * LIM[1]]
    smc = tune.ablation_gains(rbf)
    assert set(smc) == {"switching", "Lambda", "gamma", "nu", "phi", "tau_max_nm"}
    assert all(smc[k] == rbf[k] for k in smc)
    gains_from_dict("smc", smc)


def test_training_roads_are_not_held_out():
    """Tuning without peeking: no (class, speed, seed) of the cost is a held-out case."""
    from hil.campaign.heldout import load_grid

    grid = load_grid()
    held = {(c, float(v), int(s)) for c in grid["road_class"] for v in grid["speed_kmh"]
            for s in grid["seed"]}
    train = {(c, float(v), int(s)) for c, v, s in CS.road_cases}
    assert train and not (train & held)
    assert not ({s for _, _, s in CS.road_cases} & {int(s) for s in grid["seed"]})


def test_joint_limits_by_hand():
    from plant.params import BENCH

    az, el = tune.joint_limits_nm(BENCH)
    assert az == pytest.approx(500 * 0.9 * 110.0)
    # cylinder force rating binds (motor: 2π·0.9·150/0.01 ≈ 84.8 kN > 80 kN); arm at q2 = 0
    a, b, phi = 0.52, 1.30, math.radians(70.0)
    r0 = a * b * math.sin(phi) / math.sqrt(a * a + b * b - 2 * a * b * math.cos(phi))
    assert el == pytest.approx(80_000.0 * r0)


def test_optimizer_is_deterministic_for_a_fixed_seed():
    cs = tune.CostSettings(step_duration_s=2.3, road_duration_s=0.3, road_window_s=(0.0, 0.3),
                           road_cases=(("E", 30.0, 100),))
    a = tune.tune("pid", maxiter=1, pop_per_dim=1, seed=7, cs=cs)
    b = tune.tune("pid", maxiter=1, pop_per_dim=1, seed=7, cs=cs)
    assert a["nfev"] == b["nfev"] == 12  # pop_per_dim·dims·(maxiter + 1), no polish/early stop
    assert a["x_log10"] == b["x_log10"]
    assert a["cost"] == b["cost"]
