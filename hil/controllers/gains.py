"""Typed, validated controller gains: YAML dicts in, frozen dataclasses out, checked once.

Every per-axis gain is a pair ``(az, el)``; a scalar in the input is broadcast to both axes.
Every error names the dotted key, what was expected and what was got, e.g.
``controllers.smc_rbf.Lambda must be > 0, got -1``. Unknown keys are rejected.

Symbols follow the paper (Eqs. 3, 7, 10, 13–15): ``Lambda`` = Λ, ``gamma`` = γ, ``nu`` = ν
(the paper's second "γ = 10", see smc.py), ``Gamma`` = Γ, ``b`` = Gaussian width,
``eps_N``/``tau_dN`` = ε_N/τ_dN of the robust term β.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar, TypeVar

from .checks import Pair, choice, flag, number, pair

__all__ = ["Gains", "SmcGains", "SmcRbfGains", "PaperSmcRbfGains", "PidGains"]

_T = TypeVar("_T", bound="Gains")


@dataclass(frozen=True)
class Gains:
    KEY: ClassVar[str] = "controllers"

    def _set(self, name: str, value: Any) -> None:
        object.__setattr__(self, name, value)

    def _k(self, name: str) -> str:
        return f"{self.KEY}.{name}"

    def _set_pair(self, name: str, *, low: float | None = 0.0, strict: bool = True,
                  optional: bool = False) -> None:
        v = getattr(self, name)
        if optional and v is None:
            return
        self._set(name, pair(self._k(name), v, low=low, strict=strict))

    @classmethod
    def from_dict(cls: type[_T], d: Mapping[str, Any] | None, base: _T | None = None) -> _T:
        """Gains from a (YAML) mapping; missing keys keep ``base`` (default: the defaults)."""
        d = dict(d or {})
        names = [f.name for f in dataclasses.fields(cls)]
        unknown = sorted(set(d) - set(names))
        if unknown:
            raise ValueError(f"{cls.KEY}.{unknown[0]} is not a known key; expected one of "
                             f"{', '.join(names)}")
        if base is None:
            return cls(**d)
        return dataclasses.replace(base, **d)

    def to_dict(self) -> dict[str, Any]:
        """Plain dict (pairs as lists) for YAML/JSON dumps and run records."""
        out: dict[str, Any] = {}
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            out[f.name] = list(v) if isinstance(v, tuple) else v
        return out


@dataclass(frozen=True)
class SmcGains(Gains):
    """Sliding-mode controller, Eqs. 3, 7, 13, 14 (network part in :class:`SmcRbfGains`).

    Attributes
    ----------
    Lambda : (az, el), 1/s, > 0
        Sliding-surface slope Λ of Eq. 3, s = ė + Λe. Paper: diag(80, 80).
    gamma : (az, el), 1/s, > 0
        Linear reaching gain γ of Eq. 7. Paper: diag(10, 10).
    nu : (az, el), rad/s², >= 0
        Switching gain ν of Eq. 7 (printed as a second "γ = 10" in the paper). Paper: 10.
    switching : "sgn" | "sat" | "tanh"
        sw(s): the paper's sgn, or a boundary layer sat(s/φ) / tanh(s/φ). Default "sat" (bench).
    phi : (az, el), rad/s, > 0
        Boundary-layer width φ (unused with "sgn").
    eps_N, tau_dN : (az, el), N·m, >= 0
        Robust term β of Eq. 13 (magnitude ε_N + τ_dN); 0 = off, as in the paper's Eq. 14.
    tau_max_nm : (az, el), N·m, > 0, or None
        Torque limit (clip, counted); None = unlimited.
    gravity_ff : bool
        Add the model's G(q_enc) as feed-forward (needs ``model.gravity``).
    """

    KEY: ClassVar[str] = "controllers.smc"

    Lambda: Pair = (80.0, 80.0)
    gamma: Pair = (10.0, 10.0)
    nu: Pair = (10.0, 10.0)
    switching: str = "sat"
    phi: Pair = (0.05, 0.05)
    eps_N: Pair = (0.0, 0.0)
    tau_dN: Pair = (0.0, 0.0)
    tau_max_nm: Pair | None = None
    gravity_ff: bool = False

    def __post_init__(self) -> None:
        self._set_pair("Lambda")
        self._set_pair("gamma")
        self._set_pair("nu", strict=False)
        choice(self._k("switching"), self.switching, ("sgn", "sat", "tanh"))
        self._set_pair("phi")
        self._set_pair("eps_N", strict=False)
        self._set_pair("tau_dN", strict=False)
        self._set_pair("tau_max_nm", optional=True)
        flag(self._k("gravity_ff"), self.gravity_ff)

    @property
    def beta_nm(self) -> Pair:
        """The magnitude of Eq. 13's robust term β per axis, ε_N + τ_dN, N·m."""
        return (self.eps_N[0] + self.tau_dN[0], self.eps_N[1] + self.tau_dN[1])


@dataclass(frozen=True)
class PaperSmcRbfGains(SmcGains):
    """The paper's SMC-RBF, Eqs. 9, 10, 14, 15, plus the weight-bounding options.

    Attributes
    ----------
    Gamma : (az, el), > 0
        Γ of Eq. 10, applied on the right: Ŵ̇ = σ sᵀ Γ⁻¹ (column i learns at rate 1/Γ_i).
        Paper: diag(100, 100).
    centres : tuple of float
        Node centres c_j; node j's centre is c_j on all 4 inputs. Paper: −3 … 3 (7 nodes).
    b : float, > 0
        Gaussian width b of Eq. 15. Paper: 8.
    weight_bound : "none" | "sigma" | "e"
        Leakage: none (paper), σ-modification (−κŴ) or e-modification (−κ‖s‖Ŵ).
    kappa : float, >= 0
        Leakage gain κ (1/s for "sigma", s/rad... i.e. 1/‖s‖·s⁻¹ for "e").
    w_norm_max : float > 0 or None
        Clip the Frobenius norm of Ŵ after each update; None = no clip.
    """

    KEY: ClassVar[str] = "controllers.smc_rbf_paper"

    Gamma: Pair = (100.0, 100.0)
    centres: tuple[float, ...] = field(default=(-3.0, -2.0, -1.0, 0.0, 1.0, 2.0, 3.0))
    b: float = 8.0
    weight_bound: str = "none"
    kappa: float = 0.0
    w_norm_max: float | None = None

    def __post_init__(self) -> None:
        super().__post_init__()
        self._set_pair("Gamma")
        c = self.centres
        if not isinstance(c, (list, tuple)) or len(c) == 0:
            raise ValueError(f"{self._k('centres')} must be a non-empty list of numbers, "
                             f"got {c!r}")
        self._set("centres", tuple(number(f"{self._k('centres')}[{i}]", v, low=None,
                                           strict=False, orig=v) for i, v in enumerate(c)))
        self._set("b", number(self._k("b"), self.b, low=0.0, strict=True, orig=self.b))
        choice(self._k("weight_bound"), self.weight_bound, ("none", "sigma", "e"))
        self._set("kappa", number(self._k("kappa"), self.kappa, low=0.0, strict=False,
                                   orig=self.kappa))
        if self.w_norm_max is not None:
            self._set("w_norm_max", number(self._k("w_norm_max"), self.w_norm_max, low=0.0,
                                            strict=True, orig=self.w_norm_max))


@dataclass(frozen=True)
class SmcRbfGains(SmcGains):
    """SMC with the redesigned RBF compensation (hil/controllers/smc_rbf.py, its equations).

    Attributes
    ----------
    adapt_time_s : (az, el), s, > 0
        T_a: the network's learning rate is M_ii(0)·k_i / T_a,i (k_i = γ_i + ν_i/φ_i, the
        SMC's linear gain), so the output of a held input integrates the SMC's own linear
        torque with time constant T_a: the integral time Ti = Kp/Ki of a PI, comparable with
        the PID's. 0.3 s by default.
    output_max_nm : (az, el), N·m, > 0, or None
        Projection bound: |P̂_i| ≤ output_max and every |weight| ≤ output_max. None:
        0.3·tau_max_nm (then tau_max_nm must be given).
    rate_filter_s : s, > 0
        T_v of the relative-rate estimate (first-order filter of the encoder difference).
    rate_scale_rad_s : rad/s, > 0
        v0 of the input scaling x = v̂ / (|v̂| + v0): the nominal Stribeck velocity, 0.01.
    centres : tuple of float, each in (−1, 1)
        Gaussian centres on the scaled input x (the bias node is always there).
    width : float, > 0
        Gaussian width b on x.
    """

    KEY: ClassVar[str] = "controllers.smc_rbf"

    adapt_time_s: Pair = (0.3, 0.3)
    output_max_nm: Pair | None = None
    rate_filter_s: float = 0.005
    rate_scale_rad_s: float = 0.01
    centres: tuple[float, ...] = field(default=(-0.8, -0.6, -0.4, -0.2, 0.0, 0.2, 0.4, 0.6,
                                                0.8))
    width: float = 0.2

    def __post_init__(self) -> None:
        super().__post_init__()
        self._set_pair("adapt_time_s")
        self._set_pair("output_max_nm", optional=True)
        for name in ("rate_filter_s", "rate_scale_rad_s", "width"):
            self._set(name, number(self._k(name), getattr(self, name), low=0.0, strict=True,
                                   orig=getattr(self, name)))
        c = self.centres
        if not isinstance(c, (list, tuple)):
            raise ValueError(f"{self._k('centres')} must be a list of numbers in (-1, 1), "
                             f"got {c!r}")
        vals = []
        for i, v in enumerate(c):
            x = number(f"{self._k('centres')}[{i}]", v, low=None, orig=v)
            if not -1.0 < x < 1.0:
                raise ValueError(f"{self._k('centres')}[{i}] must be in (-1, 1) (the scaled "
                                 f"input's range), got {v!r}")
            vals.append(x)
        self._set("centres", tuple(vals))
        if self.output_max_nm is None:
            if self.tau_max_nm is None:
                raise ValueError(f"{self._k('output_max_nm')} must be given when tau_max_nm is "
                                 "not (the network's output bound), got None")
            self._set("output_max_nm", (0.3 * self.tau_max_nm[0], 0.3 * self.tau_max_nm[1]))


@dataclass(frozen=True)
class PidGains(Gains):
    """Per-axis PID on the inertial-angle estimate (pid.py). Defaults: the paper's gains.

    Attributes
    ----------
    Kp : (az, el), N·m/rad, >= 0. Paper: Kp1 = 1200, Kp2 = 900.
    Ki : (az, el), N·m/(rad·s), >= 0. Paper: Ki1 = 800, Ki2 = 600.
    Kd : (az, el), N·m·s/rad, >= 0. Paper: Kd1 = 35, Kd2 = 17.
    derivative : "gyro" | "filtered"
        D on measurement: −Kd·ω_gyro (default), or −Kd·(first-order filtered dθ̂/dt).
    derivative_tau_s : float, s, > 0
        Filter time constant for ``derivative = "filtered"``.
    anti_windup : "conditional" | "back_calculation" | "none"
    tracking_time_s : (az, el), s, > 0, or None
        Back-calculation tracking time T_t; None = √(T_i·T_d) (Åström), or T_i if Kd = 0.
    integral_max_nm : (az, el), N·m, > 0, or None
        Clamp of the integral term, |I| ≤ integral_max (after each increment); None = none.
    tau_max_nm : (az, el), N·m, > 0, or None
        Torque limit (clip, counted; the anti-windup acts against it); None = unlimited.
    gravity_ff : bool
        Add the model's G(q_enc) as feed-forward (needs ``model.gravity``).
    """

    KEY: ClassVar[str] = "controllers.pid"

    Kp: Pair = (1200.0, 900.0)
    Ki: Pair = (800.0, 600.0)
    Kd: Pair = (35.0, 17.0)
    derivative: str = "gyro"
    derivative_tau_s: float = 0.002
    anti_windup: str = "conditional"
    tracking_time_s: Pair | None = None
    integral_max_nm: Pair | None = None
    tau_max_nm: Pair | None = None
    gravity_ff: bool = False

    def __post_init__(self) -> None:
        self._set_pair("integral_max_nm", optional=True)
        for name in ("Kp", "Ki", "Kd"):
            self._set_pair(name, strict=False)
        choice(self._k("derivative"), self.derivative, ("gyro", "filtered"))
        self._set("derivative_tau_s", number(self._k("derivative_tau_s"),
                                              self.derivative_tau_s, low=0.0, strict=True,
                                              orig=self.derivative_tau_s))
        choice(self._k("anti_windup"), self.anti_windup,
                ("conditional", "back_calculation", "none"))
        self._set_pair("tracking_time_s", optional=True)
        self._set_pair("tau_max_nm", optional=True)
        flag(self._k("gravity_ff"), self.gravity_ff)
