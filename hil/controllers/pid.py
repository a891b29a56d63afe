"""Per-axis PID on the inertial-angle estimate: the paper's comparison controller.

Per axis, at tick k (dt_k = t_k − t_{k−1}, 0 on the first tick)::

    e_k   = qd_k − θ̂_k                                    θ̂ from InertialEstimator
    D_k   = −Kd·ω_k,  ω = ω_gyro − b̂      (derivative = "gyro", default; b̂ the drift
                                           calibration's bias, as θ̂'s)
          = −Kd·ḋ_k, ḋ_k = (T_f·ḋ_{k−1} + θ̂_k − θ̂_{k−1}) / (T_f + dt_k)   ("filtered")
    v_k   = Kp·e_k + I_k + D_k [+ G(q_enc)]
    τ_k   = clip(v_k, ±tau_max)

Choices, documented because the paper gives only the three gains:

* Derivative on measurement, not on the error, so a reference step gives no derivative kick.
  The default uses the gyro rate directly: in stabilised mode it *is* the derivative of the
  inertial angle, measured without lag or differentiation noise. ``"filtered"`` (backward-Euler
  first-order filter of dθ̂/dt, time constant ``derivative_tau_s``) is offered for a bench
  whose gyro is poor; it equals the gyro variant up to the filter lag.
* The integral is rectangular with the current error, I_k = I_{k−1} + Ki·e_k·dt_k, then
  clamped to ±``integral_max_nm`` when that is given (the bench: 0.3·tau_max, the same bound
  as the smc_rbf network's output).
* Anti-windup against ``tau_max_nm``:
  ``conditional`` (clamping): skip the increment when the output computed with the old
  integral, v⁻ = Kp·e + I_{k−1} + D [+ G], is already at or beyond the limit and e has its
  sign (integrating would push further into saturation); otherwise integrate fully.
  ``back_calculation``: I_k = I_{k−1} + dt_k·(Ki·e_k + (clip(v⁻) − v⁻)/T_t), T_t default
  √(T_i·T_d) (Åström & Hägglund), T_i = Kp/Ki, T_d = Kd/Kp (T_i if Kd = 0).
  ``none``: integrate always. Without a torque limit all three coincide.
* Optional gravity feed-forward G(q_enc) from the injected model (inside the limit).
* ``pid+level`` (hil/controllers/level.py): the model's friction feed-forward F(v̂) on the
  relative rate (inside the limit, like G) and the SMCs' freeze-while-clipped integral in
  place of ``anti_windup``. Plain ``pid`` has neither.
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
)
from .gains import PidGains
from .level import RelativeRate

__all__ = ["PidController"]


def _default_tracking_time_s(kp: float, ki: float, kd: float) -> float:
    if ki == 0.0:
        return math.inf  # no integrator to wind up
    if kp == 0.0:
        return 1.0 / ki  # pure I(+D): one "integral time" of a unit gain
    ti = kp / ki
    return math.sqrt(ti * kd / kp) if kd > 0.0 else ti


class PidController(Controller):
    """Two independent PIDs (az, el) on θ̂, D on the gyro rate, anti-windup on the limit.

    Parameters
    ----------
    gains
        :class:`PidGains` (defaults: the paper's Kp/Ki/Kd).
    reference
        Inertial reference, :class:`Reference` (or anything with ``reference(t_s)``).
    model
        Only needed for ``gains.gravity_ff``; may be None otherwise.
    dt_s
        Nominal loop period (for the estimator's dt-anomaly counter); None = not checked.

    Attributes
    ----------
    level_option : True
        It reads the ``+level`` option's fields (hil/controllers/level.py) when its gains
        have them.
    integral_nm : tuple of float
        The integral terms (az, el), N·m.
    saturation_count : int
        Ticks in which at least one axis was clipped.
    """

    level_option = True

    def __init__(self, gains: PidGains, reference: Reference | object,
                 model: NominalModel | None = None, dt_s: float | None = None) -> None:
        if gains.gravity_ff and (model is None or model.gravity is None):
            raise ValueError(f"{gains.KEY}.gravity_ff is true but the model has no gravity")
        fric = getattr(gains, "friction_ff", False)  # the +level option's fields
        if fric and (model is None or model.friction is None):
            raise ValueError(f"{gains.KEY}.friction_ff is true but the model has no friction")
        self._fric = model.friction if fric and model is not None else None
        self._rate = RelativeRate(getattr(gains, "friction_rate_filter_s", 0.005))
        self._freeze = getattr(gains, "integral_freeze", False)
        self.gains = gains
        self.model = model
        self.reference = as_reference(reference)
        self.estimator = InertialEstimator(dt_s, model.gyro_bias_rad_s if model is not None
                                           else (0.0, 0.0))
        self._sample = self.reference.sample
        self._grav = model.gravity if (gains.gravity_ff and model is not None) else None
        self._kp = gains.Kp
        self._ki = gains.Ki
        self._kd = gains.Kd
        self._filtered = gains.derivative == "filtered"
        self._tf = gains.derivative_tau_s
        self._aw = gains.anti_windup
        self._imax = gains.integral_max_nm or (math.inf, math.inf)
        lim = gains.tau_max_nm
        self.tau_max_nm = lim  # applied by Controller.update
        self._lim = lim if lim is not None else (math.inf, math.inf)  # for the anti-windup
        tt = gains.tracking_time_s
        if tt is None:
            tt = tuple(_default_tracking_time_s(gains.Kp[i], gains.Ki[i], gains.Kd[i])
                       for i in range(2))
        self.tracking_time_s: tuple[float, float] = (float(tt[0]), float(tt[1]))
        self.reset()

    def reset(self) -> None:
        self.estimator.reset()
        self._rate.reset()
        self._i = [0.0, 0.0]
        self._dfilt = [0.0, 0.0]
        self._th_prev = [0.0, 0.0]
        self.saturation_count = 0

    @property
    def integral_nm(self) -> tuple[float, float]:
        return self._i[0], self._i[1]

    def _axis(self, i: int, dt: float, e: float, th: float, om: float, g: float) -> float:
        if self._filtered:
            if dt > 0.0:
                self._dfilt[i] = (self._tf * self._dfilt[i] + (th - self._th_prev[i])) / (
                    self._tf + dt)
            self._th_prev[i] = th
            rate = self._dfilt[i]
        else:
            rate = om
        v_pd = self._kp[i] * e - self._kd[i] * rate + g  # D on measurement: no kick
        integ = self._i[i]
        inc = self._ki[i] * e * dt
        lim = self._lim[i]
        aw = self._aw
        if self._freeze:  # +level: the SMCs' kind, frozen while the demand is beyond the limit
            if -lim < v_pd + integ < lim:
                integ += inc
        elif aw == "conditional":
            v_pre = v_pd + integ
            if not ((v_pre >= lim and e > 0.0) or (v_pre <= -lim and e < 0.0)):
                integ += inc
        elif aw == "back_calculation":
            v_pre = v_pd + integ
            v_sat = lim if v_pre > lim else (-lim if v_pre < -lim else v_pre)
            integ += inc + dt * (v_sat - v_pre) / self.tracking_time_s[i]
        else:
            integ += inc
        imax = self._imax[i]
        if integ > imax:
            integ = imax
        elif integ < -imax:
            integ = -imax
        self._i[i] = integ
        return v_pd + integ

    def _compute(self, t_s: float, meas: MeasurementLike) -> tuple[float, float]:
        q1 = meas.q_az_rad
        q2 = meas.q_el_rad
        est = self.estimator
        dt = est.update(t_s, q1, q2, meas.omega_az_rad_s, meas.omega_el_rad_s)
        om1 = est.omega_az_rad_s  # gyro − b̂
        om2 = est.omega_el_rad_s
        qd1, qd2, _, _, _, _ = self._sample(t_s)
        g1 = g2 = 0.0
        if self._grav is not None:
            g1, g2 = gravity_floats(self._grav, q1, q2)
        if self._fric is not None:  # +level: friction on the relative rate, feed-forward
            v1, v2 = self._rate.update(dt, q1, q2)
            g1 += self._fric(0, v1)
            g2 += self._fric(1, v2)
        self.feedforward_nm = (g1, g2)  # what an observer must not estimate again
        th1 = est.theta_az_rad
        th2 = est.theta_el_rad
        v1 = self._axis(0, dt, qd1 - th1, th1, om1, g1)
        v2 = self._axis(1, dt, qd2 - th2, th2, om2, g2)
        return v1, v2
