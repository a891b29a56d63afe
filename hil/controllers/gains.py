"""Typed, validated controller gains, declared once (paramspec): YAML dicts in, frozen
dataclasses out, checked once.

Each field is one :func:`paramspec.param` declaration: Python type, shape, bounds, unit,
doc, C type. From it come the validation (``controllers.smc_rbf.Lambda must be > 0, got
-1``; unknown keys are rejected), the docs' gains tables (docs/parameters.md, held by
tests/test_docs_parameters.py) and the DSP kit's gains structs and enums
(hil/dspkit/gains_c.py: every field with a ``c_type`` is a member of its class's
``C_STRUCT``, beside the constants derived from them). Adding a gain is one declaration
here (tests/dspkit/test_gain_declared_once.py).

Every per-axis gain is a pair ``(az, el)``; a scalar in the input is broadcast to both axes.
Symbols follow the paper (Eqs. 3, 7, 10, 13–15): ``Lambda`` = Λ, ``gamma`` = γ, ``nu`` = ν
(the paper's second "γ = 10", see smc.py), ``Gamma`` = Γ, ``b`` = Gaussian width,
``eps_N``/``tau_dN`` = ε_N/τ_dN of the robust term β.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar, TypeVar

from paramspec import overlay, param, validate
from paramspec.cstruct import CStruct, Derived, Nested

from .checks import Pair, pair

__all__ = ["Gains", "SmcGains", "SmcRbfGains", "PaperSmcRbfGains", "PidGains"]

_T = TypeVar("_T", bound="Gains")
INF = "INFINITY"  # the C value of a limit given as None
#: the kit's RBF arrays (dspkit_gains.h DSPKIT_RBF_MAX_NODES)
RBF_NODES = "DSPKIT_RBF_MAX_NODES"


@dataclass(frozen=True)
class Gains:
    """Base of every gains set: its declared fields are checked in ``__post_init__``,
    then :meth:`_check` (the rules between fields)."""

    KEY: ClassVar[str] = "controllers"
    #: the DSP kit's struct of these gains (None: the kit has none)
    C_STRUCT: ClassVar[CStruct | None] = None

    def __post_init__(self) -> None:
        validate(self, self.KEY)
        self._check()

    def _check(self) -> None:
        """Rules between fields (after each field's own); none by default."""

    def _set(self, name: str, value: Any) -> None:
        object.__setattr__(self, name, value)

    def _k(self, name: str) -> str:
        return f"{self.KEY}.{name}"

    def _set_pair(self, name: str, *, low: float | None = 0.0, strict: bool = True,
                  optional: bool = False) -> None:
        """For gains without declarations (a plugin's): check field ``name`` as a pair."""
        v = getattr(self, name)
        if optional and v is None:
            return
        self._set(name, pair(self._k(name), v, low=low, strict=strict))

    @classmethod
    def from_dict(cls: type[_T], d: Mapping[str, Any] | None, base: _T | None = None) -> _T:
        """Gains from a (YAML) mapping; missing keys keep ``base`` (default: the defaults)."""
        return overlay(cls, d, base, cls.KEY)

    def to_dict(self) -> dict[str, Any]:
        """Plain dict (pairs as lists) for YAML/JSON dumps and run records."""
        out: dict[str, Any] = {}
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            out[f.name] = list(v) if isinstance(v, tuple) else v
        return out


def _limit(doc: str, none_doc: str = "unlimited", **kw: Any) -> Any:
    """A per-axis limit > 0 in N·m, None = none (INFINITY in C)."""
    return param(None, shape="pair", low=0.0, low_strict=True, optional=True,
                 none_doc=none_doc, unit="N·m", doc=doc, c_type="real", c_none=INF, **kw)


_SMC_STRUCT = CStruct(
    "dspkit_smc_gains_t",
    "hil.controllers.gains.SmcGains: the sliding-mode part every SMC shares (smc.py), with "
    "the Python controller's derived constant robust = eps_N + tau_dN.",
    derived=(Derived("robust", "real", lambda g, c: g.beta_nm,
                     "|Eq. 13's beta| = eps_N + tau_dN, N*m", "pair"),))


@dataclass(frozen=True)
class SmcGains(Gains):
    """Sliding-mode controller, Eqs. 3, 7, 13, 14 (network part in :class:`SmcRbfGains`).

    ``switching``: the paper's sgn, or a boundary layer sat(s/φ) / tanh(s/φ) (default "sat",
    the bench's); ``eps_N``, ``tau_dN``: Eq. 13's robust term β, 0 = off as in Eq. 14;
    ``gravity_ff`` needs ``model.gravity``. The table of docs/parameters.md lists them all.
    """

    KEY: ClassVar[str] = "controllers.smc"
    C_STRUCT: ClassVar[CStruct | None] = _SMC_STRUCT

    Lambda: Pair = param((80.0, 80.0), shape="pair", low=0.0, low_strict=True, unit="1/s",
                         doc="sliding-surface slope Λ of Eq. 3, s = ė + Λ·e (paper: 80)",
                         c_type="real")
    gamma: Pair = param((10.0, 10.0), shape="pair", low=0.0, low_strict=True, unit="1/s",
                        doc="linear reaching gain γ of Eq. 7 (paper: 10)", c_type="real")
    nu: Pair = param((10.0, 10.0), shape="pair", low=0.0, unit="rad/s²",
                     doc="switching gain ν of Eq. 7 (the paper's second \"γ = 10\")",
                     c_type="real")
    switching: str = param("sat", kind="choice", choices=("sgn", "sat", "tanh"),
                           doc="sw(s): the paper's sgn, or sat(s/φ) / tanh(s/φ)",
                           c_type="uint8_t", c_enum="DSPKIT_SW")
    phi: Pair = param((0.05, 0.05), shape="pair", low=0.0, low_strict=True, unit="rad/s",
                      doc="boundary-layer width φ (unused with sgn)", c_type="real")
    eps_N: Pair = param((0.0, 0.0), shape="pair", low=0.0, unit="N·m",
                        doc="ε_N of Eq. 13's robust term β (0 = off, as Eq. 14)")
    tau_dN: Pair = param((0.0, 0.0), shape="pair", low=0.0, unit="N·m",
                         doc="τ_dN of Eq. 13's robust term β (0 = off, as Eq. 14)")
    tau_max_nm: Pair | None = _limit("torque limit (clip, counted)")
    gravity_ff: bool = param(False, kind="flag",
                             doc="add the model's G(q_enc) as feed-forward (needs "
                                 "model.gravity; not in the C kit)")

    @property
    def beta_nm(self) -> Pair:
        """The magnitude of Eq. 13's robust term β per axis, ε_N + τ_dN, N·m."""
        return (self.eps_N[0] + self.tau_dN[0], self.eps_N[1] + self.tau_dN[1])


@dataclass(frozen=True)
class PaperSmcRbfGains(SmcGains):
    """The paper's SMC-RBF, Eqs. 9, 10, 14, 15, plus the weight-bounding options.

    Γ is applied on the right: Ŵ̇ = σ sᵀ Γ⁻¹ (column i learns at rate 1/Γ_i); node j's
    centre is c_j on all 4 inputs; ``kappa`` is 1/s for "sigma", 1/(‖s‖·s) for "e".
    """

    KEY: ClassVar[str] = "controllers.smc_rbf_paper"
    C_STRUCT: ClassVar[CStruct | None] = CStruct(
        "dspkit_smc_rbf_paper_gains_t",
        "hil.controllers.gains.PaperSmcRbfGains (smc_rbf_paper.py), with the Python "
        "controller's derived constants (inv_Gamma = 1/Gamma, rbf_k = -0.5/b^2) computed "
        "by the generator in float64, as PaperSmcRbfController.__init__ and rbf_layer "
        "compute them.",
        nested=(Nested("smc", SmcGains),),
        derived=(
            Derived("rbf_k", "real", lambda g, c: -0.5 / (g.b * g.b),
                    "rbf_layer's k = -0.5/b^2"),
            Derived("inv_Gamma", "real", lambda g, c: tuple(1.0 / x for x in g.Gamma),
                    "1/Gamma", "pair"),
            Derived("kappa", "real", lambda g, c: g.kappa if g.weight_bound != "none" else 0.0,
                    "0 when weight_bound is none"),
            Derived("n_nodes", "uint8_t", lambda g, c: len(g.centres), "len(centres)")))

    Gamma: Pair = param((100.0, 100.0), shape="pair", low=0.0, low_strict=True,
                        doc="Γ of Eq. 10, Ŵ̇ = σ sᵀ Γ⁻¹ (paper: 100)")
    centres: tuple[float, ...] = param((-3.0, -2.0, -1.0, 0.0, 1.0, 2.0, 3.0), shape="list",
                                       min_len=1, doc="node centres c_j, each on all 4 inputs "
                                       "(paper: −3 … 3)", c_type="real", c_len=RBF_NODES)
    b: float = param(8.0, low=0.0, low_strict=True, doc="Gaussian width b of Eq. 15 (paper: 8)")
    weight_bound: str = param("none", kind="choice", choices=("none", "sigma", "e"),
                              doc="leakage: none (paper), σ-modification (−κŴ) or "
                                  "e-modification (−κ‖s‖Ŵ)", c_type="uint8_t",
                              c_enum="DSPKIT_WB")
    kappa: float = param(0.0, low=0.0, doc="leakage gain κ")
    w_norm_max: float | None = param(None, low=0.0, low_strict=True, optional=True,
                                     none_doc="no clip", doc="clip of Ŵ's Frobenius norm "
                                     "after each update", c_type="real", c_none=INF)


@dataclass(frozen=True)
class SmcRbfGains(SmcGains):
    """SMC with the redesigned RBF compensation (hil/controllers/smc_rbf.py, its equations).

    T_a (``adapt_time_s``): the network's learning rate is M_ii(0)·k_i / T_a,i (k_i = γ_i +
    ν_i/φ_i, the SMC's linear gain), so the output of a held input integrates the SMC's own
    linear torque with time constant T_a: the integral time Ti = Kp/Ki of a PI, comparable
    with the PID's. ``output_max_nm`` bounds |P̂_i| and every |weight|.
    """

    KEY: ClassVar[str] = "controllers.smc_rbf"
    C_STRUCT: ClassVar[CStruct | None] = CStruct(
        "dspkit_smc_rbf_gains_t",
        "hil.controllers.gains.SmcRbfGains (smc_rbf.py), with SmcRbfController's derived "
        "constants (its AxisNetwork's gain = M_ii(0) k_i / T_a, k_exp = -0.5/width^2, "
        "p_max) taken by the generator from the Python controller itself, in float64.",
        nested=(Nested("smc", SmcGains),),
        derived=(
            Derived("k_exp", "real", lambda g, c: c.networks[0].k_exp, "-0.5/width^2"),
            Derived("gain", "real", lambda g, c: (c.networks[0].gain, c.networks[1].gain),
                    "N*m*s/rad per s: dP/dt = gain * s", "pair"),
            Derived("p_max_nm", "real",
                    lambda g, c: (c.networks[0].p_max, c.networks[1].p_max),
                    "projection bound of every weight and of P", "pair"),
            Derived("n_centres", "uint8_t", lambda g, c: len(g.centres),
                    "the Gaussian nodes; node 0 is the bias")))

    adapt_time_s: Pair = param((0.3, 0.3), shape="pair", low=0.0, low_strict=True, unit="s",
                               doc="T_a: the network integrates the SMC's linear torque "
                                   "with this time constant")
    output_max_nm: Pair | None = param(None, shape="pair", low=0.0, low_strict=True,
                                       optional=True, none_doc="0.3·tau_max_nm", unit="N·m",
                                       doc="projection bound of |P̂_i| and every |weight|")
    rate_filter_s: float = param(0.005, low=0.0, low_strict=True, unit="s",
                                 doc="T_v of the relative-rate estimate", c_type="real")
    rate_scale_rad_s: float = param(0.01, low=0.0, low_strict=True, unit="rad/s",
                                    doc="v0 of x = v̂ / (|v̂| + v0), the nominal Stribeck "
                                        "velocity", c_type="real")
    centres: tuple[float, ...] = param((-0.8, -0.6, -0.4, -0.2, 0.0, 0.2, 0.4, 0.6, 0.8),
                                       shape="list", low=-1.0, low_strict=True, high=1.0,
                                       high_strict=True, hint="the scaled input's range",
                                       doc="Gaussian centres on the scaled input x (the bias "
                                           "node is always there)", c_type="real",
                                       c_len=RBF_NODES)
    width: float = param(0.2, low=0.0, low_strict=True, doc="Gaussian width b on x")

    def _check(self) -> None:
        super()._check()
        if self.output_max_nm is None:
            if self.tau_max_nm is None:
                raise ValueError(f"{self._k('output_max_nm')} must be given when tau_max_nm is "
                                 "not (the network's output bound), got None")
            self._set("output_max_nm", (0.3 * self.tau_max_nm[0], 0.3 * self.tau_max_nm[1]))


@dataclass(frozen=True)
class PidGains(Gains):
    """Per-axis PID on the inertial-angle estimate (pid.py). Defaults: the paper's gains
    (Kp1 = 1200, Kp2 = 900, Ki1 = 800, Ki2 = 600, Kd1 = 35, Kd2 = 17)."""

    KEY: ClassVar[str] = "controllers.pid"
    C_STRUCT: ClassVar[CStruct | None] = CStruct(
        "dspkit_pid_gains_t",
        "hil.controllers.gains.PidGains; tau_max_nm = INFINITY for no limit.",
        derived=(Derived("tracking_time_s", "real", lambda g, c: c.tracking_time_s,
                         "resolved default (Astrom), INFINITY without integrator", "pair"),))

    Kp: Pair = param((1200.0, 900.0), shape="pair", low=0.0, unit="N·m/rad",
                     doc="proportional gain (paper: 1200, 900)", c_type="real")
    Ki: Pair = param((800.0, 600.0), shape="pair", low=0.0, unit="N·m/(rad·s)",
                     doc="integral gain (paper: 800, 600)", c_type="real")
    Kd: Pair = param((35.0, 17.0), shape="pair", low=0.0, unit="N·m·s/rad",
                     doc="derivative gain (paper: 35, 17)", c_type="real")
    derivative: str = param("gyro", kind="choice", choices=("gyro", "filtered"),
                            doc="D on measurement: −Kd·ω_gyro, or −Kd·(filtered dθ̂/dt)",
                            c_type="uint8_t", c_enum="DSPKIT_DERIV")
    derivative_tau_s: float = param(0.002, low=0.0, low_strict=True, unit="s",
                                    doc="filter time constant of derivative = filtered",
                                    c_type="real")
    anti_windup: str = param("conditional", kind="choice",
                             choices=("conditional", "back_calculation", "none"),
                             doc="anti-windup against tau_max_nm", c_type="uint8_t",
                             c_enum="DSPKIT_AW")
    tracking_time_s: Pair | None = param(None, shape="pair", low=0.0, low_strict=True,
                                         optional=True, none_doc="√(T_i·T_d) (Åström), or "
                                         "T_i if Kd = 0", unit="s",
                                         doc="back-calculation tracking time T_t")
    integral_max_nm: Pair | None = _limit("clamp of the integral term, |I| ≤ integral_max",
                                          none_doc="no clamp")
    tau_max_nm: Pair | None = _limit("torque limit (clip, counted; the anti-windup acts "
                                     "against it)")
    gravity_ff: bool = param(False, kind="flag",
                             doc="add the model's G(q_enc) as feed-forward (needs "
                                 "model.gravity; not in the C kit)")
