"""Gain dataclasses and the factory: validation messages name the dotted key."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from hil.controllers import (
    PAPER_GAINS,
    HoldReference,
    NominalModel,
    PaperSmcRbfController,
    PaperSmcRbfGains,
    PidController,
    PidGains,
    PlainSmcController,
    SmcGains,
    SmcRbfController,
    SmcRbfGains,
    StepReference,
    gains_from_dict,
    make_controller,
)

MODEL = NominalModel(mass_matrix=lambda q: np.eye(2))
PAPER = r"controllers\.smc_rbf_paper\."


def test_error_message_names_dotted_key() -> None:
    with pytest.raises(ValueError) as ei:
        gains_from_dict("smc_rbf", {"Lambda": -1})
    assert str(ei.value) == "controllers.smc_rbf.Lambda must be > 0, got -1"
    with pytest.raises(ValueError, match=r"^controllers\.smc\.gamma\[1\] must be > 0, got 0$"):
        gains_from_dict("smc", {"gamma": [1, 0]})
    with pytest.raises(ValueError, match=r"^controllers\.pid\.Kd\[0\] must be >= 0, got -2"):
        gains_from_dict("pid", {"Kd": [-2, 1]})


@pytest.mark.parametrize(
    ("name", "d", "msg"),
    [
        ("smc_rbf", {"Lamda": 3}, r"controllers\.smc_rbf\.Lamda is not a known key"),
        ("smc", {"Gamma": 100}, r"controllers\.smc\.Gamma is not a known key"),
        ("pid", {"Kp1": 1}, r"controllers\.pid\.Kp1 is not a known key"),
        ("smc_rbf", {"switching": "sign"}, r"controllers\.smc_rbf\.switching must be one of"),
        ("smc_rbf_paper", {"b": 0}, PAPER + r"b must be > 0, got 0"),
        ("smc_rbf_paper", {"centres": []}, PAPER + r"centres must be a non-empty"),
        ("smc_rbf_paper", {"centres": [0, "x"]}, PAPER + r"centres\[1\] must be"),
        ("smc_rbf_paper", {"kappa": -0.1}, PAPER + r"kappa must be >= 0"),
        ("smc_rbf_paper", {"weight_bound": "clip"}, PAPER + r"weight_bound must be"),
        ("smc_rbf_paper", {"w_norm_max": 0}, PAPER + r"w_norm_max must be > 0"),
        ("smc", {"phi": [0.1, 0.1, 0.1]}, r"controllers\.smc\.phi must be a number or a pair"),
        ("smc", {"nu": float("nan")}, r"controllers\.smc\.nu must be finite"),
        ("smc", {"tau_max_nm": [1, -1]}, r"controllers\.smc\.tau_max_nm\[1\] must be > 0"),
        ("smc", {"gravity_ff": "yes"}, r"controllers\.smc\.gravity_ff must be true or false"),
        ("smc", {"eps_N": True}, r"controllers\.smc\.eps_N must be a number"),
        ("pid", {"anti_windup": "clamp"}, r"controllers\.pid\.anti_windup must be one of"),
        ("pid", {"derivative_tau_s": 0}, r"controllers\.pid\.derivative_tau_s must be > 0"),
        ("pid", {"tracking_time_s": -1}, r"controllers\.pid\.tracking_time_s must be > 0"),
        ("smc_rbf", {"centres": [0, 1]}, r"controllers\.smc_rbf\.centres\[1\] must be in \(-1"),
        ("smc_rbf", {"adapt_time_s": [0.3, 0]}, r"controllers\.smc_rbf\.adapt_time_s\[1\] must be"),
        ("smc_rbf", {"width": -1, "tau_max_nm": 1}, r"controllers\.smc_rbf\.width must be > 0"),
        ("smc_rbf", {}, r"controllers\.smc_rbf\.output_max_nm must be given when tau_max_nm"),
        ("pid", {"integral_max_nm": 0}, r"controllers\.pid\.integral_max_nm must be > 0"),
        ("lqr", {}, r"controllers\.name lqr: not a known controller; give a built-in "
                    r"\(smc_rbf_paper, smc_rbf, smc, pid, adrc\), an entry point .* or "
                    r"module:Class"),
    ],
)
def test_validation_errors(name: str, d: dict, msg: str) -> None:
    with pytest.raises(ValueError, match=msg):
        gains_from_dict(name, d)


def test_scalars_broadcast_and_lists_become_tuples() -> None:
    g = gains_from_dict("smc_rbf_paper", {"Lambda": 5, "gamma": [1, 2], "centres": [0, 1]})
    assert isinstance(g, PaperSmcRbfGains)
    assert g.Lambda == (5.0, 5.0) and g.gamma == (1.0, 2.0) and g.centres == (0.0, 1.0)
    assert PaperSmcRbfGains.from_dict(g.to_dict()) == g  # round trip through plain dicts
    n = gains_from_dict("smc_rbf", {"tau_max_nm": [100, 50], "centres": [-0.5, 0.5]})
    assert n.output_max_nm == (30.0, 15.0)  # None: 0.3·tau_max
    assert n.centres == (-0.5, 0.5)
    assert SmcRbfGains.from_dict(n.to_dict()) == n


def test_gains_are_frozen() -> None:
    with pytest.raises(dataclasses.FrozenInstanceError):
        PidGains().Kp = (1.0, 1.0)  # type: ignore[misc]


def test_paper_gains_as_printed() -> None:
    s = PAPER_GAINS["smc_rbf_paper"]
    assert isinstance(s, PaperSmcRbfGains)
    assert (s.Lambda, s.Gamma, s.gamma, s.nu, s.b) == ((80, 80), (100, 100), (10, 10),
                                                        (10, 10), 8)
    assert s.centres == (-3, -2, -1, 0, 1, 2, 3) and s.switching == "sgn"
    assert s.eps_N == s.tau_dN == (0, 0) and s.weight_bound == "none"
    p = PAPER_GAINS["pid"]
    assert (p.Kp, p.Ki, p.Kd) == ((1200, 900), (800, 600), (35, 17))
    assert p == PidGains()  # paper gains are the PID defaults
    assert not isinstance(PAPER_GAINS["smc"], (SmcRbfGains, PaperSmcRbfGains))


def test_make_controller_builds_each_kind() -> None:
    ref = StepReference()
    assert isinstance(make_controller("smc_rbf", {"tau_max_nm": 10}, ref, MODEL, 1e-3),
                      SmcRbfController)
    assert isinstance(make_controller("smc_rbf_paper", {}, ref, MODEL, 1e-3),
                      PaperSmcRbfController)
    smc = make_controller("smc", {"Lambda": 5}, ref, MODEL, 1e-3)
    assert type(smc) is PlainSmcController
    assert isinstance(make_controller("pid", None, ref, None, 1e-3), PidController)
    c = make_controller("smc_rbf_paper", PAPER_GAINS["smc_rbf_paper"], HoldReference(), MODEL,
                        1e-3)
    assert c.gains is PAPER_GAINS["smc_rbf_paper"]


def test_make_controller_rejects_bad_inputs() -> None:
    ref = StepReference()
    with pytest.raises(ValueError, match="controllers.dt_s must be > 0"):
        make_controller("pid", {}, ref, None, 0.0)
    with pytest.raises(ValueError, match="needs a model"):
        make_controller("smc", {}, ref, None, 1e-3)
    with pytest.raises(TypeError):
        make_controller("smc", SmcRbfGains(tau_max_nm=(1.0, 1.0)), ref, MODEL, 1e-3)
    with pytest.raises(TypeError):
        make_controller("smc", PaperSmcRbfGains(), ref, MODEL, 1e-3)
    with pytest.raises(TypeError):
        make_controller("pid", SmcGains(), ref, MODEL, 1e-3)
    with pytest.raises(TypeError):
        make_controller("pid", {}, object(), None, 1e-3)


def test_make_controller_accepts_bare_callables_as_hil_compose_passes_them() -> None:
    from typing import NamedTuple

    class Meas(NamedTuple):
        q_az_rad: float
        q_el_rad: float
        omega_az_rad_s: float
        omega_el_rad_s: float

    grav = lambda q: np.array([0.0, 50.0])  # noqa: E731
    c = make_controller("smc", {"gravity_ff": True, "Lambda": 1, "gamma": 1, "nu": 0},
                        HoldReference(1.0, 0.0), lambda q: 2.0 * np.eye(2), 1e-3, gravity=grav)
    # τ = M·γ·s + G = 2·1·(1·1) + 0, 0 + 50
    assert c.update(0.0, Meas(0.0, 0.0, 0.0, 0.0)) == (2.0, 50.0)
    p = make_controller("pid", {"gravity_ff": True, "Kp": 0, "Ki": 0, "Kd": 0},
                        HoldReference(), None, 1e-3, gravity=grav)
    assert p.update(0.0, Meas(0.0, 0.0, 0.0, 0.0)) == (0.0, 50.0)
    with pytest.raises(ValueError, match="needs a model"):
        make_controller("smc", {}, HoldReference(), None, 1e-3, gravity=grav)
    with pytest.raises(ValueError, match="controllers.pid.gravity_ff"):
        make_controller("pid", {"gravity_ff": True}, HoldReference(), None, 1e-3)
