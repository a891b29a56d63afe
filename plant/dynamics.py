"""Eq. 1 of the paper, extended with hull motion, rotor inertia and an equilibrator.

Public functions (numpy, for analysis and tests) give the terms of Eq. 1 for a still hull:
:func:`mass_matrix`, :func:`coriolis` (the vector C(q, q̇)·q̇), :func:`gravity`,
:func:`friction`. M(q) is written once, in :func:`mass_entries_cos` (with its slope
:func:`mass_slope`); :func:`mass_entries` gives the four entries as floats for a controller's
per-tick model. :func:`derivative` is the one formula the scalar integrator uses; it is
written with plain arithmetic and the functions of a namespace ``xp`` so the same code runs
on Python floats with ``math`` (the real-time :class:`plant.Plant`) and on numpy arrays (the
equivalence tests). :class:`plant.batch.BatchPlant` runs a fused numpy copy of
:func:`rk4_step` instead, :mod:`plant.batch.kernel`, held equal to this one by
tests/plant/test_plant_batch_kernel.py. :func:`coefficients` turns :class:`PlantParams`
into the flat tuple of numbers they read. The model is documented in docs/plant.md.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np

from plant.actuators import dead_zone, el_torque_per_motor_torque, torque_arm, torque_arm_sc
from plant.params import PlantParams


class Coefficients(NamedTuple):
    """Precomputed numbers of the derivative (floats for one plant, arrays for a batch)."""

    m11_0: Any  # ½m1R1² + m2R1², kg·m²
    b: Any  # m2·R1·R2, kg·m²
    c: Any  # ⅓m2R2² = M22, kg·m²
    g: Any  # m/s²
    grav_mass: Any  # m2·l_cm not balanced by a counter-mass, kg·m (× (g+a_z)·cos(q2+θ))
    eq_spring: Any  # spring equilibrator torque amplitude, N·m (× cos q2)
    fv1: Any  # azimuth viscous, N·m·s/rad
    fc1: Any  # azimuth Coulomb, N·m
    fsc1: Any  # azimuth static − Coulomb, N·m
    ivs1: Any  # 1 / Stribeck velocity, s/rad
    ive1: Any  # 1 / smoothing velocity, s/rad
    fv2: Any
    fc2: Any
    fsc2: Any
    ivs2: Any
    ive2: Any
    td1: Any  # τd1, N·m
    td2: Any  # τd2, N·m
    jr1: Any  # N²·Jm azimuth, kg·m²
    k1: Any  # joint torque per motor torque, azimuth (N·η)
    k2: Any  # elevation: 2π·η_s/lead (per m of arm) or η_s (ideal joint-torque source)
    jm2: Any  # elevation rotor inertia × (2π/lead)² (linkage) or × 1 (ideal), kg·m²(/m²)
    la: Any  # linkage a, m
    lb: Any  # linkage b, m
    phi0: Any  # linkage φ0, rad
    sphi0: Any  # sin φ0
    cphi0: Any  # cos φ0
    ks: Any  # backlash stiffness, N·m/rad
    alpha: Any  # backlash half gap, rad
    cs: Any  # backlash damping, N·m·s/rad


class Flags(NamedTuple):
    """Structure of the model (must be the same for every plant of a batch)."""

    backlash: bool
    linkage: bool


def coefficients(p: PlantParams) -> Coefficients:
    """Flatten ``p`` into the numbers :func:`derivative` reads."""
    body, az, el = p.body, p.actuator.az, p.actuator.el
    m2l = body.m2_kg * body.l_cm_m
    eq = p.equilibrator
    bal = (1.0 - eq.unbalance) * m2l if eq.enabled else 0.0
    grav_mass = m2l - (bal if eq.kind == "mass" else 0.0)
    eq_spring = bal * body.g_m_s2 if eq.kind == "spring" else 0.0
    fa, fe = p.friction.az, p.friction.el
    lk = el.linkage
    if lk is None:
        k2, jm2, la, lb, phi0 = el.screw_efficiency, el.rotor_inertia_kg_m2, 1.0, 1.0, 1.0
    else:
        k2 = el_torque_per_motor_torque(el)
        jm2 = el.rotor_inertia_kg_m2 * (2.0 * math.pi / el.lead_m) ** 2
        la, lb, phi0 = lk.a_m, lk.b_m, lk.phi0_rad
    bl = az.backlash
    return Coefficients(
        m11_0=0.5 * body.m1_kg * body.r1_m**2 + body.m2_kg * body.r1_m**2,
        b=body.m2_kg * body.r1_m * body.r2_m,
        c=body.m2_kg * body.r2_m**2 / 3.0,
        g=body.g_m_s2,
        grav_mass=grav_mass,
        eq_spring=eq_spring,
        fv1=fa.viscous_nm_s_rad, fc1=fa.coulomb_nm, fsc1=fa.static_nm - fa.coulomb_nm,
        ivs1=1.0 / fa.stribeck_rad_s, ive1=1.0 / fa.smoothing_rad_s,
        fv2=fe.viscous_nm_s_rad, fc2=fe.coulomb_nm, fsc2=fe.static_nm - fe.coulomb_nm,
        ivs2=1.0 / fe.stribeck_rad_s, ive2=1.0 / fe.smoothing_rad_s,
        td1=p.disturbance.tau_az_nm,
        td2=p.disturbance.tau_el_nm,
        jr1=az.reflected_inertia_kg_m2,
        k1=az.gear_ratio * az.efficiency,
        k2=k2, jm2=jm2, la=la, lb=lb, phi0=phi0, sphi0=math.sin(phi0), cphi0=math.cos(phi0),
        ks=bl.stiffness_nm_rad, alpha=bl.half_gap_rad, cs=bl.damping_nm_s_rad,
    )


def flags(p: PlantParams) -> Flags:
    return Flags(backlash=p.actuator.az.backlash.enabled, linkage=p.actuator.el.linkage is not None)


def mass_entries_cos(cos_q_el: Any, k: Coefficients) -> tuple[Any, Any, Any, Any]:
    """Eq. 1 M(q) as its entries (M11, M12, M21, M22), kg·m², from cos q2 (relative
    elevation). Floats or numpy arrays alike (plain arithmetic): the one place M is written.
    Bodies only: the reflected rotor inertia is not included."""
    m11 = k.m11_0 + cos_q_el * (k.b + k.c * cos_q_el)  # Eq. 1 M11 (Horner: fewest operations)
    return m11, 0.0, 0.0, k.c  # Eq. 1: M12 = M21 = 0, M22 = ⅓m2R2²


def mass_entries(q_el_rad: float, k: Coefficients) -> tuple[float, float, float, float]:
    """Eq. 1 M(q) entries (M11, M12, M21, M22), kg·m², at the relative elevation q_el_rad
    (M does not depend on q_az): floats, ``math`` only, cheap enough for a controller's tick.
    ``k`` is :func:`coefficients` of the plant (or of the controller's nominal model)."""
    return mass_entries_cos(math.cos(q_el_rad), k)


def mass_slope(sin_q_el: Any, cos_q_el: Any, k: Coefficients) -> Any:
    """−∂M11/∂q2 = b·sin q2 + c·sin 2q2, kg·m²/rad, from sin q2 and cos q2 (floats or arrays):
    the only q-dependence of M, hence of C(q, q̇) (Eq. 1)."""
    return sin_q_el * (k.b + 2.0 * k.c * cos_q_el)


def stribeck(xp: Any, v: Any, fv: Any, fc: Any, fsc: Any, ivs: Any, ive: Any) -> Any:
    """Smooth Stribeck friction torque at relative rate v, N·m (tanh(v/v_eps) for sgn v)."""
    x = v * ivs
    return fv * v + (fc + fsc * xp.exp(-x * x)) * xp.tanh(v * ive)


def derivative(xp: Any, k: Coefficients, fl: Flags,
               q2: Any, w1: Any, w2: Any, wm: Any, qm_minus_q1: Any,
               tm1: Any, tm2: Any,
               psi_d: Any, psi_dd: Any, th: Any, th_d: Any, th_dd: Any, a_z: Any,
               ) -> tuple[Any, Any, Any]:
    """Accelerations (q̈1, q̈2, θ̈m) of the joints and of the azimuth motor side, rad/s².

    Parameters: q2 relative elevation (rad), w1, w2 relative rates (rad/s), wm and
    qm_minus_q1 the joint-referred motor rate and shaft twist (backlash only, else ignored),
    tm1, tm2 the lagged motor torques (N·m), hull yaw rate/acceleration psi_d/psi_dd, pitch
    th/th_d/th_dd (rad, rad/s, rad/s²) and vertical acceleration a_z (m/s², up positive).

    With inertial rates p = q̇ + ḣ and M(q2) of Eq. 1 (the relative elevation sets the
    turret's inertia about its own axis), Lagrange's equations give
        M(q)(q̈ + ḧ) + Ṁ·p − ½·pᵀ(∂M/∂q)p + Jr·q̈ + ½·J̇r·q̇2 + G + F(q̇) + τd = τ,
    Ṁ = ∂M/∂q2·q̇2 (relative rate). For a still hull this is Eq. 1 with the C(q, q̇)q̇ of
    PAPER-NOTES; with Jr = 0 and ḣ = 0 it is Eq. 1 exactly.
    """
    sin2 = xp.sin(q2)
    cos2 = xp.cos(q2)
    # Eq. 1 M(q); M12 = M21 = 0, so the 2×2 solve below decouples.
    m11, _, _, m22 = mass_entries_cos(cos2, k)
    dm = mass_slope(sin2, cos2, k)  # −∂M11/∂q2
    p1 = w1 + psi_d
    cor1 = -dm * p1 * w2  # (C p)1 = Ṁ11·p1
    cor2 = 0.5 * dm * p1 * p1  # (C p)2 = −½·∂M11/∂q2·p1²
    # Eq. 1 G2 = ½m2gR2·cos q2, here on the inertial elevation and in the hull's accelerating
    # frame, minus what the equilibrator supplies.
    # cos(q2 + θ) by angle addition (θ is one hull sample: cheap even for a batch)
    cos_inertial = cos2 * xp.cos(th) - sin2 * xp.sin(th)
    grav2 = k.grav_mass * (k.g + a_z) * cos_inertial - k.eq_spring * cos2
    fr1 = stribeck(xp, w1, k.fv1, k.fc1, k.fsc1, k.ivs1, k.ive1)
    fr2 = stribeck(xp, w2, k.fv2, k.fc2, k.fsc2, k.ivs2, k.ive2)
    if fl.linkage:
        r, dr = torque_arm_sc(xp, sin2, cos2, k.la, k.lb, k.sphi0, k.cphi0)
        tau2 = k.k2 * r * tm2
        jr2 = k.jm2 * r * r  # Jm·(2π·r/lead)²: the rotor turns at (2π/lead)·r(q2)·q̇2
        half_djr2 = k.jm2 * r * dr  # ½·dJr2/dq2
    else:
        tau2 = k.k2 * tm2
        jr2 = k.jm2
        half_djr2 = 0.0
    # Eq. 1 row 2 (τd2 of the paper's printed "[τd2, τd2]" read as [τd1, τd2]: a typo).
    a2 = (tau2 - m22 * th_dd - cor2 - half_djr2 * w2 * w2 - grav2 - fr2 - k.td2) / (m22 + jr2)
    if fl.backlash:
        dz = dead_zone(qm_minus_q1, k.alpha)
        shaft = k.ks * dz + k.cs * (wm - w1) * (dz != 0.0)
        # Eq. 1 row 1 (τd1; see the typo note above); the rotor is a separate body here.
        a1 = (shaft - m11 * psi_dd - cor1 - fr1 - k.td1) / m11
        am = (k.k1 * tm1 - shaft) / k.jr1
    else:
        a1 = (k.k1 * tm1 - m11 * psi_dd - cor1 - fr1 - k.td1) / (m11 + k.jr1)
        am = 0.0 * a1
    return a1, a2, am


def rk4_step(xp: Any, k: Coefficients, fl: Flags, h: float,
             q1: Any, q2: Any, w1: Any, w2: Any, qm: Any, wm: Any,
             tm0: tuple[Any, Any], tmh: tuple[Any, Any], tmf: tuple[Any, Any],
             H0: tuple[Any, ...], Hh: tuple[Any, ...], Hf: tuple[Any, ...],
             ) -> tuple[Any, Any, Any, Any, Any, Any]:
    """One classical RK4 step of :func:`derivative`: new (q1, q2, w1, w2, qm, wm).

    ``tm0/tmh/tmf`` are the motor torques and ``H0/Hh/Hf`` the hull samples
    (ψ, ψ̇, ψ̈, θ, θ̇, θ̈, a_z) at t, t + h/2 and t + h. Run by :class:`plant.Plant` (floats,
    ``math``); :class:`plant.batch.BatchPlant` runs its fused copy
    :meth:`plant.batch.kernel.Rk4Kernel.step`, held equal to this function by
    tests/plant/test_plant_batch_kernel.py.
    """
    hh = 0.5 * h
    f = derivative
    a1, a2, am = f(xp, k, fl, q2, w1, w2, wm, qm - q1, tm0[0], tm0[1],
                   H0[1], H0[2], H0[3], H0[4], H0[5], H0[6])
    v1b, v2b, vmb = w1 + hh * a1, w2 + hh * a2, wm + hh * am
    b1, b2, bm = f(xp, k, fl, q2 + hh * w2, v1b, v2b, vmb, qm - q1 + hh * (wm - w1),
                   tmh[0], tmh[1], Hh[1], Hh[2], Hh[3], Hh[4], Hh[5], Hh[6])
    v1c, v2c, vmc = w1 + hh * b1, w2 + hh * b2, wm + hh * bm
    c1, c2, cm = f(xp, k, fl, q2 + hh * v2b, v1c, v2c, vmc, qm - q1 + hh * (vmb - v1b),
                   tmh[0], tmh[1], Hh[1], Hh[2], Hh[3], Hh[4], Hh[5], Hh[6])
    v1d, v2d, vmd = w1 + h * c1, w2 + h * c2, wm + h * cm
    d1, d2, dm = f(xp, k, fl, q2 + h * v2c, v1d, v2d, vmd, qm - q1 + h * (vmc - v1c),
                   tmf[0], tmf[1], Hf[1], Hf[2], Hf[3], Hf[4], Hf[5], Hf[6])
    h6 = h / 6.0
    q1n = q1 + h6 * (w1 + 2.0 * (v1b + v1c) + v1d)
    q2n = q2 + h6 * (w2 + 2.0 * (v2b + v2c) + v2d)
    w1n = w1 + h6 * (a1 + 2.0 * (b1 + c1) + d1)
    w2n = w2 + h6 * (a2 + 2.0 * (b2 + c2) + d2)
    if fl.backlash:
        qmn = qm + h6 * (wm + 2.0 * (vmb + vmc) + vmd)
        wmn = wm + h6 * (am + 2.0 * (bm + cm) + dm)
        return q1n, q2n, w1n, w2n, qmn, wmn
    return q1n, q2n, w1n, w2n, q1n, w1n  # rigid drive: the motor side is the turret


def end_stop(xp: Any, q_el_rad: Any, dq_el_rad_s: Any, el_min_rad: Any, el_max_rad: Any,
             ) -> tuple[Any, Any, Any]:
    """Hard end stops on the relative elevation after a step: (q2, q̇2, at_stop) with a
    position outside [el_min_rad, el_max_rad] clamped and the outward velocity set to 0.

    Floats with ``math`` (branches) or arrays with ``numpy`` (per plant; the inputs are
    returned unchanged when no plant is outside).
    """
    if xp is math:
        if q_el_rad > el_max_rad:
            return el_max_rad, (0.0 if dq_el_rad_s > 0.0 else dq_el_rad_s), True
        if q_el_rad < el_min_rad:
            return el_min_rad, (0.0 if dq_el_rad_s < 0.0 else dq_el_rad_s), True
        return q_el_rad, dq_el_rad_s, False
    hi = q_el_rad > el_max_rad
    lo = q_el_rad < el_min_rad
    stop = hi | lo
    if not stop.any():
        return q_el_rad, dq_el_rad_s, stop
    outward = (hi & (dq_el_rad_s > 0.0)) | (lo & (dq_el_rad_s < 0.0))
    q = xp.where(hi, el_max_rad, xp.where(lo, el_min_rad, q_el_rad))
    return q, xp.where(outward, 0.0, dq_el_rad_s), stop


def applied_torques(xp: Any, k: Coefficients, fl: Flags, q1: Any, q2: Any, w1: Any,
                    qm: Any, wm: Any, tm1: Any, tm2: Any) -> tuple[Any, Any]:
    """Joint torques the actuators apply at this state, N·m: azimuth N·η·T (or the backlash
    shaft torque), elevation 2π·η_s/lead·r(q2)·T (or η_s·T for the ideal drive)."""
    if fl.backlash:
        dz = dead_zone(qm - q1, k.alpha)
        tau1 = k.ks * dz + k.cs * (wm - w1) * (dz != 0.0)
    else:
        tau1 = k.k1 * tm1
    if fl.linkage:
        r, _ = torque_arm(xp, q2, k.la, k.lb, k.phi0)
        return tau1, k.k2 * r * tm2
    return tau1, k.k2 * tm2


# --------------------------------------------------------------------------------------------
# Terms of Eq. 1 for a still hull (numpy; not used in the hot path)


def mass_matrix(q: Any, params: PlantParams) -> np.ndarray:
    """Eq. 1 M(q), kg·m², shape (2, 2) (bodies only; rotor inertia not included)."""
    m11, m12, m21, m22 = mass_entries(float(np.asarray(q, dtype=float)[1]), coefficients(params))
    return np.array([[m11, m12], [m21, m22]])


def coriolis(q: Any, dq: Any, params: PlantParams) -> np.ndarray:
    """The vector C(q, q̇)·q̇ of Eq. 1, N·m (the printed C is not the Christoffel
    factorisation but its product with q̇ equals it; PAPER-NOTES)."""
    q2 = float(np.asarray(q, dtype=float)[1])
    dq1, dq2 = (float(x) for x in np.asarray(dq, dtype=float))
    s = mass_slope(math.sin(q2), math.cos(q2), coefficients(params))  # −∂M11/∂q2
    return np.array([-s * dq1 * dq2, 0.5 * s * dq1 * dq1])


def gravity(q: Any, params: PlantParams) -> np.ndarray:
    """Eq. 1 G(q) = [0, ½m2·g·R2·cos q2] minus the equilibrator, N·m (still hull, a_z = 0)."""
    k = coefficients(params)
    q2 = float(np.asarray(q, dtype=float)[1])
    return np.array([0.0, k.grav_mass * k.g * math.cos(q2) - k.eq_spring * math.cos(q2)])


def friction(dq: Any, params: PlantParams) -> np.ndarray:
    """F(q̇) of Eq. 1: smooth Stribeck friction on the relative rates, N·m."""
    k = coefficients(params)
    dq1, dq2 = (float(x) for x in np.asarray(dq, dtype=float))
    return np.array([stribeck(math, dq1, k.fv1, k.fc1, k.fsc1, k.ivs1, k.ive1),
                     stribeck(math, dq2, k.fv2, k.fc2, k.fsc2, k.ivs2, k.ive2)])
