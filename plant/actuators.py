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

The helpers run on floats (``math``) and on numpy arrays alike, so :class:`plant.Plant` and
:class:`plant.batch.BatchPlant` share them: they use only arithmetic, ``abs`` and functions
of the namespace ``xp`` passed in; :func:`limit` and :func:`lag_stages` branch where a
float comparison is cheaper than a numpy call.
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


def lag_stages(xp: Any, tm_nm: Any, demand_nm: Any, decay_half: Any, decay_full: Any,
               ) -> tuple[Any, Any, Any]:
    """The lagged motor torque over one tick at s = 0+, h/2 and h, N·m (exact solution
    T(s) = T_dem + (T0 − T_dem)·e^(−s/lag) of dT/dt = (T_dem − T)/lag; no lag: T = T_dem
    from t0+ on).

    ``tm_nm`` is T0, ``demand_nm`` the held demand, ``decay_*`` :func:`lag_decay` of h/2 and
    h (0 for no lag). Floats with ``math`` or arrays with ``numpy``; the decays may be
    arrays (one lag per plant) or floats (one lag for all).
    """
    e = tm_nm - demand_nm
    if isinstance(decay_full, float):  # one lag for all: no elementwise choice
        start = tm_nm if decay_full > 0.0 else demand_nm
    else:
        start = xp.where(decay_full > 0.0, tm_nm, demand_nm)
    return start, demand_nm + e * decay_half, demand_nm + e * decay_full


def limit(xp: Any, value: Any, bound: Any) -> tuple[Any, Any]:
    """Clamp ``value`` to ±bound; returns (clamped, saturated). Floats with ``math`` (two
    comparisons) or arrays with ``numpy`` (elementwise; ``bound`` a float or an array)."""
    if xp is math:
        if value > bound:
            return bound, True
        if value < -bound:
            return -bound, True
        return value, False
    clamped = xp.minimum(xp.maximum(value, -bound), bound)
    return clamped, clamped != value


def az_demand(xp: Any, tau_cmd_nm: Any, k1: Any, torque_max_nm: Any) -> tuple[Any, Any]:
    """Azimuth motor torque demand T = τ/(N·η) clamped to ±T_max, N·m at the motor, and
    whether it saturated. ``k1`` = N·η (:attr:`plant.dynamics.Coefficients.k1`). Floats or
    arrays as :func:`limit`."""
    return limit(xp, tau_cmd_nm / k1, torque_max_nm)


def el_demand(xp: Any, tau_cmd_nm: Any, r_m: Any, k2: Any, force_max_n: Any,
              torque_max_nm: Any) -> tuple[Any, Any]:
    """Elevation motor torque demand, N·m at the motor, and whether force or torque
    saturated. Floats or arrays as :func:`limit`.

    ``r_m`` is the torque arm r(q2) at the tick's start (:func:`torque_arm`), or None for the
    ideal joint-torque source (PAPER); ``k2`` joint torque per motor torque
    (:attr:`plant.dynamics.Coefficients.k2`: 2π·η_s/lead per m of arm, or η_s when ideal).
    With the linkage, F = τ/r is clamped to ±force_max_n, then T = F/k2 to ±torque_max_nm.
    """
    if r_m is None:
        return limit(xp, tau_cmd_nm / k2, torque_max_nm)
    force, sat_f = limit(xp, tau_cmd_nm / r_m, force_max_n)
    torque, sat_t = limit(xp, force / k2, torque_max_nm)
    return torque, sat_f | sat_t


def az_motor_demand(tau_cmd_nm: float, act: AzimuthActuatorParams) -> tuple[float, bool]:
    """:func:`az_demand` of one plant (floats) from its parameters."""
    return az_demand(math, tau_cmd_nm, act.gear_ratio * act.efficiency, act.motor_torque_max_nm)


def el_motor_demand(tau_cmd_nm: float, q2_rad: float,
                    act: ElevationActuatorParams) -> tuple[float, bool]:
    """:func:`el_demand` of one plant (floats) from its parameters, the torque arm taken at
    the tick's start, r(q2)."""
    lk = act.linkage
    if lk is None:  # ideal joint-torque source (PAPER)
        return el_demand(math, tau_cmd_nm, None, act.screw_efficiency, math.inf,
                         act.motor_torque_max_nm)
    r, _ = torque_arm(math, q2_rad, lk.a_m, lk.b_m, lk.phi0_rad)
    return el_demand(math, tau_cmd_nm, r, el_torque_per_motor_torque(act), act.force_max_n,
                     act.motor_torque_max_nm)


def el_torque_per_motor_torque(act: ElevationActuatorParams) -> float:
    """Joint torque per motor torque of the elevation drive: 2π·η_s/lead per m of arm (the
    ball screw), or η_s for the ideal joint-torque source."""
    if act.linkage is None:
        return act.screw_efficiency
    return 2.0 * math.pi * act.screw_efficiency / act.lead_m


def el_joint_torque_max_nm(q2_rad: float, act: ElevationActuatorParams) -> float:
    """Largest joint-side elevation torque at q2, N·m (the smaller of force and motor limit)."""
    lk = act.linkage
    if lk is None:
        return act.screw_efficiency * act.motor_torque_max_nm
    r, _ = torque_arm(math, q2_rad, lk.a_m, lk.b_m, lk.phi0_rad)
    by_motor = el_torque_per_motor_torque(act) * act.motor_torque_max_nm
    return min(by_motor * r, act.force_max_n * r)
