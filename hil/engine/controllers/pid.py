"""The PID of hil/controllers/pid.py for N runs at once (numpy, one array per state).

A vectorised copy of :class:`hil.controllers.PidController` (``_axis`` and ``_compute``):
the same per-axis law, the same anti-windup variants and integral clamp, the same order
of operations;
held equal to it by tests/engine/test_controllers.py (1e-9 on the same
measurement sequences). It is built from a scalar controller (the one hil.run.factory
builds), so the gains are validated once and the derived constants (the back-calculation
tracking times, the torque limit) are the scalar's own.
"""

from __future__ import annotations

import math

import numpy as np

from hil.controllers import PidController

from .base import BatchController, BatchTorques

__all__ = ["BatchPid"]


class BatchPid(BatchController):
    """Two PIDs (az, el) per run on θ̂, D on the gyro rate, anti-windup on the limit."""

    def __init__(self, scalar: PidController, n: int) -> None:
        super().__init__(scalar, n)
        gains = scalar.gains
        self._kp, self._ki, self._kd = gains.Kp, gains.Ki, gains.Kd
        self._filtered = gains.derivative == "filtered"
        self._tf = gains.derivative_tau_s
        self._aw = gains.anti_windup
        lim = gains.tau_max_nm
        self._lim = lim if lim is not None else (math.inf, math.inf)
        self._imax = gains.integral_max_nm or (math.inf, math.inf)
        self.tracking_time_s = scalar.tracking_time_s
        self.reset()

    def _reset_law(self) -> None:
        self.estimator.reset()
        z = np.zeros(self.n)
        self._i = [z, z]
        self._dfilt = [z, z]
        self._th_prev = [z, z]

    @property
    def integral_nm(self) -> tuple[np.ndarray, np.ndarray]:
        return self._i[0], self._i[1]

    def _axis(self, i: int, dt: float, e: np.ndarray, th: np.ndarray, om: np.ndarray
              ) -> np.ndarray:
        if self._filtered:
            if dt > 0.0:
                self._dfilt[i] = (self._tf * self._dfilt[i] + (th - self._th_prev[i])) / (
                    self._tf + dt)
            self._th_prev[i] = th
            rate = self._dfilt[i]
        else:
            rate = om
        v_pd = self._kp[i] * e - self._kd[i] * rate  # D on measurement: no kick
        integ = self._i[i]
        inc = self._ki[i] * e * dt
        lim = self._lim[i]
        aw = self._aw
        if aw == "conditional":
            v_pre = v_pd + integ
            hold = ((v_pre >= lim) & (e > 0.0)) | ((v_pre <= -lim) & (e < 0.0))
            integ = np.where(hold, integ, integ + inc)
        elif aw == "back_calculation":
            v_pre = v_pd + integ
            v_sat = np.clip(v_pre, -lim, lim)
            integ = integ + (inc + dt * (v_sat - v_pre) / self.tracking_time_s[i])
        else:
            integ = integ + inc
        imax = self._imax[i]
        integ = np.minimum(np.maximum(integ, -imax), imax)  # the clamp of the scalar law
        self._i[i] = integ
        return v_pd + integ

    def _compute(self, t_s: float, q_az_rad: np.ndarray, q_el_rad: np.ndarray,
                 omega_az_rad_s: np.ndarray, omega_el_rad_s: np.ndarray) -> BatchTorques:
        est = self.estimator
        dt = est.update(t_s, q_az_rad, q_el_rad, omega_az_rad_s, omega_el_rad_s)
        qd1, qd2, _, _, _, _ = self._sample(t_s)
        th1 = est.theta_az_rad
        th2 = est.theta_el_rad
        v1 = self._axis(0, dt, qd1 - th1, th1, est.omega_az_rad_s)  # gyro − b̂
        v2 = self._axis(1, dt, qd2 - th2, th2, est.omega_el_rad_s)
        return v1, v2
