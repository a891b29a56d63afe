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
    r = synthetic(kind_road, CS.road_duration_s, False)
    if road_tau is not None:
        r.tau_cmd_nm = road_tau
    return tune.cost_from_runs(s, r, LIM, CS)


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
    names = {c: {n for n, _, _, _ in tune.SPACES[c]} for c in tune.CONTROLLERS}
    assert names["smc"] == {"Lambda", "gamma", "nu", "phi"}
    assert names["smc_rbf"] == names["smc"] | {"Gamma", "kappa"}
    assert names["pid"] == {"Kp", "Ki", "Kd"}
    gamma = [(lo, hi) for n, _, lo, hi in tune.SPACES["smc_rbf"] if n == "Gamma"]
    assert all(lo <= -6 and hi >= 2 for lo, hi in gamma)  # learning rate up to 1e6, down to 1e-2


def test_gains_from_vector_sets_the_same_limit_for_everyone():
    for c in tune.CONTROLLERS:
        x = np.array([0.5 * (lo + hi) for _, _, lo, hi in tune.SPACES[c]])
        g = tune.gains_from_vector(c, x, LIM)
        assert g["tau_max_nm"] == list(LIM)
        from hil.controllers import gains_from_dict

        gains_from_dict(c, g)  # validates


def test_joint_limits_by_hand():
    from plant.params import BENCH

    az, el = tune.joint_limits_nm(BENCH)
    assert az == pytest.approx(500 * 0.9 * 110.0)
    # cylinder force rating binds (motor: 2π·0.9·150/0.01 ≈ 84.8 kN > 80 kN); arm at q2 = 0
    a, b, phi = 0.52, 1.30, math.radians(70.0)
    r0 = a * b * math.sin(phi) / math.sqrt(a * a + b * b - 2 * a * b * math.cos(phi))
    assert el == pytest.approx(80_000.0 * r0)


def test_optimizer_is_deterministic_for_a_fixed_seed():
    cs = tune.CostSettings(step_duration_s=2.3, road_duration_s=0.3, road_window_s=(0.0, 0.3))
    a = tune.tune("pid", maxiter=1, popsize=5, seed=7, cs=cs)
    b = tune.tune("pid", maxiter=1, popsize=5, seed=7, cs=cs)
    assert a["nfev"] == b["nfev"] == 10  # popsize * (maxiter + 1), no polish, no early stop
    assert a["x_log10"] == b["x_log10"]
    assert a["cost"] == b["cost"]
