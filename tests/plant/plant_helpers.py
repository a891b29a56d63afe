"""Shared helpers for the plant tests."""

from __future__ import annotations

import math

import numpy as np

from plant.excitation import HullMotion


def sine_pitch(amp_rad: float, f_hz: float, duration_s: float, dt_s: float,
               yaw_amp_rad: float = 0.0, accel_z_amp: float = 0.0) -> HullMotion:
    """Analytic hull pitch θ = A·(1 − cos ωt) (and yaw alike, heave a_z = B·sin 1.3ωt):
    it starts at rest, so a gun at rest relative to the hull is also inertially still."""
    t = np.arange(int(round(duration_s / dt_s)) + 1) * dt_s
    w = 2.0 * math.pi * f_hz
    s, c = np.sin(w * t), np.cos(w * t)
    return HullMotion(
        t_s=t,
        yaw_rad=yaw_amp_rad * (1 - c), yaw_rate_rad_s=yaw_amp_rad * w * s,
        yaw_acc_rad_s2=yaw_amp_rad * w * w * c,
        pitch_rad=amp_rad * (1 - c), pitch_rate_rad_s=amp_rad * w * s,
        pitch_acc_rad_s2=amp_rad * w * w * c,
        accel_z_m_s2=accel_z_amp * np.sin(1.3 * w * t),
    )
