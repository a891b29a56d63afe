"""The level field (hil/controllers/level.py): pid+level and smc+level against what they
are said to be, and pid / smc themselves unchanged."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hil.controllers import HoldReference, NominalModel, StepReference, make_controller
from hil.controllers import registry as reg
from hil.controllers.model import FRICTION_SMOOTHING_RAD_S
from tests.controllers.meas import Meas

DT_S = 1e-3
LIM = (49500.0, 41521.0)
COULOMB = (600.0, 300.0)
VISCOUS = (200.0, 100.0)
PID = {"Kp": [4.0e6, 1.5e7], "Ki": [2.7e6, 2.7e7], "Kd": [8.0e5, 1.0e6],
       "tau_max_nm": list(LIM), "integral_max_nm": [14850.0, 12456.3]}
SMC = {"Lambda": [5.39, 14.8], "gamma": [20.6, 39.4], "nu": [0.0016, 1.25],
       "phi": [0.0032, 0.31], "tau_max_nm": list(LIM)}


def friction(axis: int, v: float) -> float:
    return VISCOUS[axis] * v + COULOMB[axis] * math.tanh(v / FRICTION_SMOOTHING_RAD_S)


def model(with_friction: bool = True) -> NominalModel:
    m = np.diag([34000.0, 20000.0])
    return NominalModel(mass_matrix=lambda q: m, friction=friction if with_friction else None)


def meas(n: int, seed: int = 5, scale: float = 2e-5) -> list[Meas]:
    rng = np.random.default_rng(seed)
    q = np.cumsum(rng.normal(0, scale, (n, 2)), axis=0)  # the encoders (the hull moves)
    w = rng.normal(0, 1e-3, (n, 2))  # the gyros
    return [Meas(q[k, 0], q[k, 1], w[k, 0], w[k, 1]) for k in range(n)]


def test_pid_level_adds_the_models_friction_on_the_filtered_encoder_rate() -> None:
    """With Ki = 0 (no integral to differ) pid+level = pid + F(v̂), v̂ the first-order
    filter (T_v) of the encoder difference, computed here from its own recurrence."""
    g = {**PID, "Ki": 0.0}
    ref = HoldReference()
    lev = make_controller("pid+level", g, ref, model(), DT_S)
    plain = make_controller("pid", g, ref, model(), DT_S)
    tv = 0.005
    v = [0.0, 0.0]
    prev = None
    ms = meas(300)
    for k, m in enumerate(ms):
        q = (m.q_az_rad, m.q_el_rad)
        if prev is not None:
            v = [(tv * v[i] + q[i] - prev[i]) / (tv + DT_S) for i in range(2)]
        prev = q
        want = [u + friction(i, v[i]) for i, u in enumerate(plain.update(k * DT_S, m))]
        want = [max(-lim, min(lim, w)) for w, lim in zip(want, LIM, strict=True)]
        assert lev.update(k * DT_S, m) == pytest.approx(want, rel=1e-12, abs=1e-9)


def test_pid_level_freezes_its_integral_whatever_the_sign_of_e() -> None:
    """The demand saturated negative by the rate term while e > 0: the conditional
    anti-windup (plain pid) integrates (e pushes out of saturation), the SMCs' kind
    (pid+level) does not integrate at all while the demand is beyond the limit."""
    ms = [Meas(-0.01, -0.01, 0.2, 0.2)] * 40  # θ̂ = -0.01 + 0.2 t: e > 0 for 50 ms
    out = {}
    for name, extra in (("pid", {}), ("pid+level", {"friction_ff": False})):
        c = make_controller(name, {**PID, **extra}, HoldReference(), model(), DT_S)
        for k, m in enumerate(ms):
            tau = c.update(k * DT_S, m)
            assert tau[1] == -LIM[1]  # saturated throughout
        out[name] = c.integral_nm
    assert out["pid+level"] == (0.0, 0.0)
    assert out["pid"][1] > 1000.0


def test_pid_and_smc_themselves_are_unchanged() -> None:
    """Plain pid with a model that has friction is the pid without one (no feed-forward),
    and its gains type and the smc row are today's."""
    ms = meas(200)
    a = make_controller("pid", PID, HoldReference(), model(True), DT_S)
    b = make_controller("pid", PID, HoldReference(), model(False), DT_S)
    assert [a.update(k * DT_S, m) for k, m in enumerate(ms)] == [
        b.update(k * DT_S, m) for k, m in enumerate(ms)]
    assert reg.REGISTRY["pid"].gains.__name__ == "PidGains"
    assert reg.REGISTRY["smc"].gains.__name__ == "SmcGains"


def test_smc_level_is_smc_rbf_with_the_bias_node_alone() -> None:
    """smc+level's integral is the smc_rbf network with its Gaussian nodes removed: the
    same torque, tick by tick, as smc_rbf with ``centres: []``."""
    ta = [0.16, 0.058]
    ref = StepReference(0.05, 0.01, 0.005)
    lev = make_controller("smc+level", {**SMC, "integral_time_s": ta}, ref, model(), DT_S)
    rbf = make_controller("smc_rbf", {**SMC, "adapt_time_s": ta, "centres": []}, ref,
                          model(), DT_S)
    for k, m in enumerate(meas(400)):
        assert lev.update(k * DT_S, m) == pytest.approx(rbf.update(k * DT_S, m), rel=1e-12,
                                                         abs=1e-9)
    assert lev.networks[1].updates > 0


def test_level_options_are_checked() -> None:
    with pytest.raises(ValueError, match=r"^controllers\.pid\+level\.friction_ff must be true"):
        reg.gains_from_dict("pid+level", {"friction_ff": 1})
    with pytest.raises(ValueError, match=r"^controllers\.smc\+level\.integral_time_s must be"):
        reg.gains_from_dict("smc+level", {"integral_time_s": 0, "tau_max_nm": 1.0})
    with pytest.raises(ValueError, match=r"friction_ff is true but the model has no friction"):
        make_controller("pid+level", PID, HoldReference(), model(False), DT_S)
