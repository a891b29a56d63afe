"""Shared helpers for the plant tests."""

from __future__ import annotations

import math

import numpy as np

from plant.excitation import HullMotion


def sine_pitch(amp_rad: float, f_hz: float, duration_s: float, dt_s: float,
               yaw_amp_rad: float = 0.0, accel_z_amp: float = 0.0) -> HullMotion:
    """Analytic sinusoidal hull pitch (and optionally yaw / vertical acceleration)."""
    t = np.arange(int(round(duration_s / dt_s)) + 1) * dt_s
    w = 2.0 * math.pi * f_hz
    s, c = np.sin(w * t), np.cos(w * t)
    return HullMotion(
        t_s=t,
        yaw_rad=yaw_amp_rad * s, yaw_rate_rad_s=yaw_amp_rad * w * c,
        yaw_acc_rad_s2=-yaw_amp_rad * w * w * s,
        pitch_rad=amp_rad * s, pitch_rate_rad_s=amp_rad * w * c,
        pitch_acc_rad_s2=-amp_rad * w * w * s,
        accel_z_m_s2=accel_z_amp * np.sin(1.3 * w * t),
    )
