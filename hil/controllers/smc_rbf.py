"""Sliding-mode control with RBF-network compensation (the paper's Eq. 14), and plain SMC.

One implementation serves both: :class:`SmcRbfController` with ``use_rbf=False`` (or its thin
subclass :class:`PlainSmcController`) is the ablation with Ŵ ≡ 0.

The law, per tick at time ``t_s`` (SI units; axis 1 az, axis 2 el)::

    θ̂          = InertialEstimator (encoder at start + ∫ gyro)        inertial angle, rad
    e          = qd − θ̂,  ė = dqd − ω_gyro                               Eq. 2
    s          = ė + Λ e                                                  Eq. 3
    τ          = M(q_enc) (ν sw(s) + γ s) + Ŵᵀ σ(x) [+ β] [+ G(q_enc)]     Eq. 14 (+ options)
    σ_j(x)     = exp(−‖x − c_j‖² / (2 b²)),  x = [e1, e2, q1, q2]         Eq. 15, sign fixed
    dŴ/dt      = σ(x) sᵀ Γ⁻¹  [− κ Ŵ  |  − κ ‖s‖ Ŵ]                        Eq. 10, Γ on the right

Departures from the paper, each also marked at its line:

* Eq. 15 prints ``exp(+‖x−c‖²/(2b²))``: a typo (it grows without bound); we use ``exp(−…)``.
* Eq. 10 prints Ŵ̇ = Γ⁻¹ σ sᵀ with Ŵ 7×2 and Γ 2×2: it only type-checks as σ sᵀ Γ⁻¹.
* "γ = diag(10,10), γ = 10": the second γ is the switching gain ν.
* Centres "c = [−3 … 3]" with 4 inputs: read as 7 nodes, node j centred at c_j on *every*
  input, i.e. c_j = j·[1, 1, 1, 1], j = −3 … 3.
* Eq. 14 has no equivalent-control term (the network is meant to learn P of Eq. 5): kept.
* β of Eq. 13 is printed −(ε_N + τ_dN)·sgn(s). In Eq. 5, ṡ = M⁻¹(P − τ + τ_d): a torque
  term enters ṡ with a minus sign, so the term that *reduces* |s| (the purpose stated under
  Eq. 13) is **+**(ε_N + τ_dN)·sw(s) added to τ, the same sign as ν·sw(s). We implement that;
  the printed minus only holds in the paper's Lyapunov bookkeeping, not in the torque.
* The rate feedback is the gyro (inertial) rate and e uses the inertial estimate θ̂, as a
  stabilizer in stabilised mode does; M(q) and the network input q use the encoder angles.
* Ŵ is integrated by explicit Euler with the estimator's dt: Ŵ(t_k) = Ŵ(t_{k−1}) +
  dt_k·Ŵ̇(t_{k−1}), so τ_k uses weights that do not yet depend on the tick-k measurement.

The hot path uses plain floats and ``math``: at 7 nodes × 4 inputs numpy's per-call overhead
dominates (see ``python -m hil.bench.controllers``).
"""

from __future__ import annotations

import math

import numpy as np

from .base import (
    Controller,
    InertialEstimator,
    MeasurementLike,
    NominalModel,
    Reference,
    as_reference,
    gravity_floats,
    mass_matrix_floats,
)
from .gains import SmcGains, SmcRbfGains

__all__ = ["SmcRbfController", "PlainSmcController", "switch", "rbf_layer"]


def switch(kind: str, s: float, phi: float) -> float:
    """The switching function sw(s): ``sgn`` (Eq. 7), ``sat(s/φ)`` or ``tanh(s/φ)``."""
    if kind == "sgn":
        return float((s > 0.0) - (s < 0.0))
    if kind == "sat":
        r = s / phi
        return 1.0 if r > 1.0 else (-1.0 if r < -1.0 else r)
    if kind == "tanh":
        return math.tanh(s / phi)
    raise ValueError(f"unknown switching function {kind!r}")


def rbf_layer(x: tuple[float, ...], centres: tuple[float, ...], b: float) -> list[float]:
    """Eq. 15 with the sign fixed: σ_j = exp(−‖x − c_j·1‖² / (2b²)) for each centre c_j."""
    k = -0.5 / (b * b)  # paper prints exp(+…): typo, the Gaussian must decay
    out = []
    for c in centres:
        d2 = 0.0
        for xi in x:
            d = xi - c
            d2 += d * d
        out.append(math.exp(k * d2))
    return out


class SmcRbfController(Controller):
    """SMC with RBF compensation (Eq. 14), or plain SMC when ``use_rbf`` is False.

    Parameters
    ----------
    gains
        :class:`SmcRbfGains` (or :class:`SmcGains` when ``use_rbf`` is False).
    reference
        Inertial reference, :class:`Reference` (or anything with ``reference(t_s)``).
    model
        Nominal model; ``model.mass_matrix(q_enc)`` is used every tick.
    dt_s
        Nominal loop period (for the estimator's dt-anomaly counter); None = not checked.
    use_rbf
        Network on/off; default: on iff ``gains`` is an :class:`SmcRbfGains`.

    Attributes
    ----------
    saturation_count : int
        Ticks in which at least one axis was clipped to ``gains.tau_max_nm``.
    """

    def __init__(self, gains: SmcGains, reference: Reference | object, model: NominalModel,
                 dt_s: float | None = None, *, use_rbf: bool | None = None) -> None:
        if use_rbf is None:
            use_rbf = isinstance(gains, SmcRbfGains)
        if use_rbf and not isinstance(gains, SmcRbfGains):
            raise TypeError("use_rbf=True needs SmcRbfGains (Gamma, centres, b, ...)")
        if gains.gravity_ff and model.gravity is None:
            raise ValueError(f"{gains.KEY}.gravity_ff is true but the model has no gravity")
        self.gains = gains
        self.model = model
        self.use_rbf = use_rbf
        self.reference = as_reference(reference)
        self.estimator = InertialEstimator(dt_s)
        self._sample = self.reference.sample
        self._mass = model.mass_matrix
        self._grav = model.gravity if gains.gravity_ff else None
        self._sw = gains.switching
        self._l1, self._l2 = gains.Lambda
        self._g1, self._g2 = gains.gamma
        self._n1, self._n2 = gains.nu
        self._p1, self._p2 = gains.phi
        self._r1 = gains.eps_N[0] + gains.tau_dN[0]
        self._r2 = gains.eps_N[1] + gains.tau_dN[1]
        self._robust = self._r1 > 0.0 or self._r2 > 0.0
        self.tau_max_nm = gains.tau_max_nm  # applied by Controller.update
        if isinstance(gains, SmcRbfGains):
            self._centres = gains.centres
            self._b = gains.b
            self._ig1, self._ig2 = 1.0 / gains.Gamma[0], 1.0 / gains.Gamma[1]
            self._wb = gains.weight_bound
            self._kappa = gains.kappa if gains.weight_bound != "none" else 0.0
            self._wmax = gains.w_norm_max
        else:
            self._centres = ()
        self.reset()

    # ------------------------------------------------------------------ state
    def reset(self) -> None:
        self.estimator.reset()
        n = len(self._centres)
        self._w1 = [0.0] * n  # column 1 of Ŵ (az output)
        self._w2 = [0.0] * n  # column 2 of Ŵ (el output)
        self._sig_prev: list[float] | None = None
        self._s_prev = (0.0, 0.0)
        self._s = (0.0, 0.0)
        self._sig: list[float] = [0.0] * n
        self.saturation_count = 0

    @property
    def W(self) -> np.ndarray:
        """Current weight estimate Ŵ, shape (n_nodes, 2) (a copy)."""
        return np.array([self._w1, self._w2]).T.reshape(len(self._centres), 2)

    @W.setter
    def W(self, value: np.ndarray) -> None:
        w = np.asarray(value, dtype=float)
        if w.shape != (len(self._centres), 2):
            raise ValueError(f"W must have shape ({len(self._centres)}, 2), got {w.shape}")
        self._w1 = w[:, 0].tolist()
        self._w2 = w[:, 1].tolist()

    @property
    def s(self) -> tuple[float, float]:
        """Sliding variable of the last tick (Eq. 3), rad/s."""
        return self._s

    @property
    def sigma(self) -> list[float]:
        """Hidden-layer output σ(x) of the last tick."""
        return list(self._sig)

    # ------------------------------------------------------------------ hot path
    def _adapt(self, dt: float) -> None:
        """Explicit Euler step of Eq. 10 (+ leakage) with the previous tick's σ, s and Ŵ."""
        sig = self._sig_prev
        if sig is None or dt == 0.0:
            return
        s1, s2 = self._s_prev
        a1 = dt * s1 * self._ig1  # σ sᵀ Γ⁻¹: Γ on the right, the only form that type-checks
        a2 = dt * s2 * self._ig2
        w1, w2 = self._w1, self._w2
        if self._kappa:
            # σ-mod: −κŴ; e-mod: −κ‖s‖Ŵ (Ioannou / Narendra–Annaswamy, leakage not Γ-weighted)
            k = self._kappa if self._wb == "sigma" else self._kappa * math.hypot(s1, s2)
            f = 1.0 - dt * k
            for j, sj in enumerate(sig):
                w1[j] = f * w1[j] + a1 * sj
                w2[j] = f * w2[j] + a2 * sj
        else:
            for j, sj in enumerate(sig):
                w1[j] += a1 * sj
                w2[j] += a2 * sj
        wmax = self._wmax
        if wmax is not None:
            nrm = math.sqrt(sum(v * v for v in w1) + sum(v * v for v in w2))
            if nrm > wmax:
                f = wmax / nrm
                self._w1 = [v * f for v in w1]
                self._w2 = [v * f for v in w2]

    def _compute(self, t_s: float, meas: MeasurementLike) -> tuple[float, float]:
        q1 = meas.q_az_rad
        q2 = meas.q_el_rad
        om1 = meas.omega_az_rad_s
        om2 = meas.omega_el_rad_s
        est = self.estimator
        dt = est.update(t_s, q1, q2, om1, om2)
        qd1, qd2, dqd1, dqd2, _, _ = self._sample(t_s)
        e1 = qd1 - est.theta_az_rad  # Eq. 2 on the inertial estimate
        e2 = qd2 - est.theta_el_rad
        s1 = (dqd1 - om1) + self._l1 * e1  # Eq. 3, rate feedback = gyro
        s2 = (dqd2 - om2) + self._l2 * e2
        self._s = (s1, s2)
        sw = self._sw
        if sw == "sat":  # inline: the bench default, the hot case
            r1 = s1 / self._p1
            r2 = s2 / self._p2
            sw1 = 1.0 if r1 > 1.0 else (-1.0 if r1 < -1.0 else r1)
            sw2 = 1.0 if r2 > 1.0 else (-1.0 if r2 < -1.0 else r2)
        else:
            sw1 = switch(sw, s1, self._p1)
            sw2 = switch(sw, s2, self._p2)
        m11, m12, m21, m22 = mass_matrix_floats(self._mass, q1, q2)
        a1 = self._n1 * sw1 + self._g1 * s1  # Eq. 14: ν sw(s) + γ s ("γ = 10" read as ν)
        a2 = self._n2 * sw2 + self._g2 * s2
        tau1 = m11 * a1 + m12 * a2
        tau2 = m21 * a1 + m22 * a2
        if self._robust:
            # Eq. 13's β with the sign that reduces |s| (printed −…, see module docstring)
            tau1 += self._r1 * sw1
            tau2 += self._r2 * sw2
        if self.use_rbf:
            self._adapt(dt)
            sig = rbf_layer((e1, e2, q1, q2), self._centres, self._b)
            p1 = 0.0
            p2 = 0.0
            for w1j, w2j, sj in zip(self._w1, self._w2, sig, strict=True):
                p1 += w1j * sj  # P̂ = Ŵᵀσ(x), Eq. 9
                p2 += w2j * sj
            tau1 += p1
            tau2 += p2
            self._sig = sig
            self._sig_prev = sig
            self._s_prev = (s1, s2)
        if self._grav is not None:
            g1, g2 = gravity_floats(self._grav, q1, q2)
            tau1 += g1
            tau2 += g2
        return tau1, tau2


class PlainSmcController(SmcRbfController):
    """Plain SMC: Eq. 14 without the network (Ŵ ≡ 0), the ablation of the RBF term."""

    def __init__(self, gains: SmcGains, reference: Reference | object, model: NominalModel,
                 dt_s: float | None = None) -> None:
        super().__init__(gains, reference, model, dt_s, use_rbf=False)
