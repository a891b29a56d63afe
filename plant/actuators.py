"""Actuator models: joint-side torque demand → motor torque / cylinder force → limits →
first-order current-loop lag → applied joint torque.

Chain per tick (the demand is held over the tick, zero-order hold):

- azimuth: motor torque demand T = τ_cmd / (N·η), clamped to ±motor_torque_max_nm;
  applied joint torque = N·η·T_lag (or, with backlash, the shaft torque of the dead zone);
- elevation: cylinder force F = τ_cmd / r(q2) clamped to ±force_max_n, motor torque
  T = F·lead / (2π·η_s) clamped to ±motor_torque_max_nm; applied joint torque
  = 2π·η_s/lead · r(q2) · T_lag.

The lag dT/dt = (T_dem − T)/lag_s is solved exactly over a tick,
T(t0 + s) = T_dem + (T0 − T_dem)·exp(−s/lag_s), so a step reaches 63.2 % at s = lag_s
whatever dt is, and the RK4 stages see the exact torque at their times.

The helpers run on floats (``math``) and on numpy arrays alike: they use only arithmetic,
``abs`` and functions of the namespace ``xp`` passed in.
"""

from __future__ import annotations

import math
from typing import Any

from plant.params import AzimuthActuatorParams, ElevationActuatorParams


def torque_arm(xp: Any, q2: Any, a_m: Any, b_m: Any, phi0_rad: Any) -> tuple[Any, Any]:
    """Cylinder torque arm r(q2) = a·b·sin φ / L, φ = φ0 + q2, and dr/dq2, in m and m/rad.

    L = √(a² + b² − 2ab·cos φ) is the cylinder length; r = dL/dq2 (virtual work), and
    dr/dq2 = (a·b·cos φ − r²)/L.
    """
    phi = phi0_rad + q2
    ab = a_m * b_m
    cp = xp.cos(phi)
    length = xp.sqrt(a_m * a_m + b_m * b_m - 2.0 * ab * cp)
    r = ab * xp.sin(phi) / length
    return r, (ab * cp - r * r) / length


def torque_arm_sc(xp: Any, sin_q2: Any, cos_q2: Any, a_m: Any, b_m: Any, sin_phi0: Any,
                  cos_phi0: Any) -> tuple[Any, Any]:
    """:func:`torque_arm` from sin q2, cos q2 and sin φ0, cos φ0 (angle addition): the hot
    path has sin q2, cos q2 already and saves two transcendental calls."""
    sp = sin_phi0 * cos_q2 + cos_phi0 * sin_q2
    cp = cos_phi0 * cos_q2 - sin_phi0 * sin_q2
    ab = a_m * b_m
    length = xp.sqrt(a_m * a_m + b_m * b_m - 2.0 * ab * cp)
    r = ab * sp / length
    return r, (ab * cp - r * r) / length


def cylinder_length(xp: Any, q2: Any, a_m: Any, b_m: Any, phi0_rad: Any) -> Any:
    """Cylinder length L(q2), m."""
    return xp.sqrt(a_m * a_m + b_m * b_m - 2.0 * a_m * b_m * xp.cos(phi0_rad + q2))


def dead_zone(delta: Any, alpha: Any) -> Any:
    """Backlash dead zone: Δ − α·sgn Δ for |Δ| > α, else 0 (= max(Δ−α, 0) + min(Δ+α, 0))."""
    hi = delta - alpha
    lo = delta + alpha
    return 0.5 * (hi + abs(hi)) + 0.5 * (lo - abs(lo))


def lag_decay(dt_s: float, lag_s: float) -> float:
    """exp(−dt/lag): the fraction of the old lagged value left after dt (0 for no lag)."""
    return math.exp(-dt_s / lag_s) if lag_s > 0 else 0.0


def limit(value: float, bound: float) -> tuple[float, bool]:
    """Clamp ``value`` to ±bound; returns (clamped, saturated)."""
    if value > bound:
        return bound, True
    if value < -bound:
        return -bound, True
    return value, False


def az_motor_demand(tau_cmd_nm: float, act: AzimuthActuatorParams) -> tuple[float, bool]:
    """Azimuth motor torque demand, N·m at the motor, and whether it saturated."""
    return limit(tau_cmd_nm / (act.gear_ratio * act.efficiency), act.motor_torque_max_nm)


def el_motor_demand(tau_cmd_nm: float, q2_rad: float,
                    act: ElevationActuatorParams) -> tuple[float, bool]:
    """Elevation motor torque demand, N·m at the motor, and whether force or torque saturated.

    The joint torque demand is converted with the torque arm at the tick's start, r(q2).
    """
    lk = act.linkage
    if lk is None:  # ideal joint-torque source (PAPER)
        return limit(tau_cmd_nm / act.screw_efficiency, act.motor_torque_max_nm)
    r, _ = torque_arm(math, q2_rad, lk.a_m, lk.b_m, lk.phi0_rad)
    force, sat_f = limit(tau_cmd_nm / r, act.force_max_n)
    torque, sat_t = limit(force * act.lead_m / (2.0 * math.pi * act.screw_efficiency),
                          act.motor_torque_max_nm)
    return torque, sat_f or sat_t


def el_joint_torque_max_nm(q2_rad: float, act: ElevationActuatorParams) -> float:
    """Largest joint-side elevation torque at q2, N·m (the smaller of force and motor limit)."""
    lk = act.linkage
    if lk is None:
        return act.screw_efficiency * act.motor_torque_max_nm
    r, _ = torque_arm(math, q2_rad, lk.a_m, lk.b_m, lk.phi0_rad)
    by_motor = 2.0 * math.pi * act.screw_efficiency / act.lead_m * act.motor_torque_max_nm
    return min(by_motor * r, act.force_max_n * r)
