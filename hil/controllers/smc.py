"""The sliding-mode part every SMC shares (Eqs. 2, 3, 7, 13, 14), and plain SMC.

Per tick at time ``t_s`` (SI units; axis 1 az, axis 2 el)::

    θ̂, ω       = InertialEstimator (encoder at start + ∫ (gyro − b̂))   inertial angle, rate
    e          = qd − θ̂,  ė = dqd − ω                                    Eq. 2
    s          = ė + Λ e                                                 Eq. 3
    u          = M(q_enc) (ν sw(s) + γ s) [+ β] [+ G(q_enc)]              Eq. 14 without P̂
    τ          = u + P̂                                                   P̂ from the network hook

:class:`SlidingModeController` computes u and asks the hook :meth:`_compensate` for the
network's P̂; :class:`PlainSmcController` is the hook returning 0 (the ablation of either
network), hil/controllers/smc_rbf_paper.py is the paper's network and
hil/controllers/smc_rbf.py the redesigned one.

Departures from the paper in this part, each also marked at its line:

* "γ = diag(10,10), γ = 10": the second γ is the switching gain ν.
* Eq. 14 has no equivalent-control term (the network is meant to learn P of Eq. 5): kept.
* β of Eq. 13 is printed −(ε_N + τ_dN)·sgn(s). In Eq. 5, ṡ = M⁻¹(P − τ + τ_d): a torque
  term enters ṡ with a minus sign, so the term that *reduces* |s| (the purpose stated under
  Eq. 13) is **+**(ε_N + τ_dN)·sw(s) added to τ, the same sign as ν·sw(s). We implement that;
  the printed minus only holds in the paper's Lyapunov bookkeeping, not in the torque.
* ``sgn`` (Eq. 7) or a boundary layer ``sat(s/φ)`` / ``tanh(s/φ)`` (bench default: sat).
* The rate feedback is the gyro (inertial) rate less the drift calibration's bias, and e
  uses the inertial estimate θ̂, as a stabilizer in stabilised mode does; M(q) uses the
  encoder angles and the DSP's own model (never the plant's parameters).

The hot path uses plain floats and ``math``: numpy's per-call overhead would dominate.
"""

from __future__ import annotations

import math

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
from .gains import SmcGains

__all__ = ["SlidingModeController", "PlainSmcController", "switch"]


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


class SlidingModeController(Controller):
    """Eq. 14's sliding-mode torque u plus the compensation P̂ of the hook :meth:`_compensate`.

    Parameters
    ----------
    gains
        :class:`SmcGains` (or a subclass carrying a network's gains).
    reference
        Inertial reference, :class:`Reference` (or anything with ``reference(t_s)``).
    model
        The DSP's nominal model; ``model.mass_matrix(q_enc)`` is used every tick.
    dt_s
        Nominal loop period (for the estimator's dt-anomaly counter); None = not checked.

    Attributes
    ----------
    saturation_count : int
        Ticks in which at least one axis was clipped to ``gains.tau_max_nm``.
    """

    def __init__(self, gains: SmcGains, reference: Reference | object, model: NominalModel,
                 dt_s: float | None = None) -> None:
        if gains.gravity_ff and model.gravity is None:
            raise ValueError(f"{gains.KEY}.gravity_ff is true but the model has no gravity")
        self.gains = gains
        self.model = model
        self.reference = as_reference(reference)
        self.estimator = InertialEstimator(dt_s, model.gyro_bias_rad_s)
        self._sample = self.reference.sample
        self._mass = model.mass_matrix
        self._grav = model.gravity if gains.gravity_ff else None
        self._sw = gains.switching
        self._l1, self._l2 = gains.Lambda
        self._g1, self._g2 = gains.gamma
        self._n1, self._n2 = gains.nu
        self._p1, self._p2 = gains.phi
        self._r1, self._r2 = gains.beta_nm
        self._robust = self._r1 > 0.0 or self._r2 > 0.0
        self.tau_max_nm = gains.tau_max_nm  # applied by Controller.update
        self._s = (0.0, 0.0)

    # ------------------------------------------------------------------ state
    def reset(self) -> None:
        self.estimator.reset()
        self._s = (0.0, 0.0)
        self.saturation_count = 0
        self._reset_network()

    def _reset_network(self) -> None:
        """Forget the network's state (weights, filters); none in plain SMC."""

    @property
    def s(self) -> tuple[float, float]:
        """Sliding variable of the last tick (Eq. 3), rad/s."""
        return self._s

    # ------------------------------------------------------------------ hot path
    def _compensate(self, dt: float, e1: float, e2: float, q1: float, q2: float,
                    s1: float, s2: float, u1: float, u2: float) -> tuple[float, float]:
        """The network's P̂ (N·m) given this tick's errors, encoder angles, s and the torque
        u computed so far; plain SMC: none."""
        return 0.0, 0.0

    def _compute(self, t_s: float, meas: MeasurementLike) -> tuple[float, float]:
        q1 = meas.q_az_rad
        q2 = meas.q_el_rad
        est = self.estimator
        dt = est.update(t_s, q1, q2, meas.omega_az_rad_s, meas.omega_el_rad_s)
        qd1, qd2, dqd1, dqd2, _, _ = self._sample(t_s)
        e1 = qd1 - est.theta_az_rad  # Eq. 2 on the inertial estimate
        e2 = qd2 - est.theta_el_rad
        s1 = (dqd1 - est.omega_az_rad_s) + self._l1 * e1  # Eq. 3, rate feedback = gyro − b̂
        s2 = (dqd2 - est.omega_el_rad_s) + self._l2 * e2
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
        if self._grav is not None:
            g1, g2 = gravity_floats(self._grav, q1, q2)
            tau1 += g1
            tau2 += g2
        p1, p2 = self._compensate(dt, e1, e2, q1, q2, s1, s2, tau1, tau2)
        return tau1 + p1, tau2 + p2


class PlainSmcController(SlidingModeController):
    """Plain SMC: Eq. 14 without the network (P̂ ≡ 0), the ablation of either network."""
