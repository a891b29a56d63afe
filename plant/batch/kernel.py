"""The fused numpy RK4 step of N plants: the fast copy of :func:`plant.dynamics.rk4_step`
over :func:`plant.dynamics.derivative`.

:class:`Rk4Kernel` computes what ``rk4_step(numpy, k, fl, h, …)`` would for N plants at once,
rearranged for numpy: the state is one (2m, N) array (q1, q2[, qm], q̇1, q̇2[, q̇m]; m = 3
with backlash) so the RK4 bookkeeping is a few operations on the whole stack, both friction
axes run as one (2, N) block (:func:`plant.dynamics.stribeck`), sin/cos of q2 and the torque
arm are computed once per stage (the stage-1 ones also serve the elevation force limit of
the caller), the hull-only terms once per hull time (t + h/2 serves stages 2 and 3, t + h is
reused as the next tick's t), gravity cos(q2 + θ) is expanded so its θ part is hull-only,
coefficients equal over the batch are plain floats, structurally zero terms are skipped and
scratch arrays are preallocated.

Held equal to :func:`plant.dynamics.derivative` and :func:`plant.dynamics.rk4_step` (to
rounding) by tests/plant/test_plant_batch_kernel.py (``test_kernel_step_equals_rk4_step``,
``test_kernel_derivative_equals_derivative``) on random states, hull inputs and spread
parameters, with and without the linkage, lag, backlash and each equilibrator; anything
changed in ``derivative`` must be changed here.

Called, not copied: the backlash dead zone (:func:`plant.actuators.dead_zone`). Copied in
place for speed, with the measurement that made it necessary, in :meth:`Rk4Kernel.geometry`:
M(q) and its slope (:func:`plant.dynamics.mass_entries_cos`,
:func:`plant.dynamics.mass_slope`) and the torque arm (:func:`plant.actuators.torque_arm_sc`).
Everything around the step (demands and limits, lag, end stops, encoders, hull sampling) is
not in the kernel: :class:`plant.batch.BatchPlant` calls the functions the scalar
:class:`plant.Plant` calls.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np

from plant.actuators import dead_zone
from plant.dynamics import Coefficients, Flags


def uniform(a: Any) -> float | np.ndarray:
    """A per-plant coefficient array as one float when all plants share the value."""
    a = np.asarray(a, dtype=float)
    return float(a.flat[0]) if np.all(a == a.flat[0]) else a


def _pair(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Stack az/el coefficients for the (2, N) friction block: (2, 1) when each is uniform."""
    ua, ub = uniform(a), uniform(b)
    if isinstance(ua, float) and isinstance(ub, float):
        return np.array([[ua], [ub]])
    return np.stack(np.broadcast_arrays(np.asarray(a, float), np.asarray(b, float)))


class Geometry(NamedTuple):
    """What the derivative needs of q2 (arrays (N,), valid until the next
    :meth:`Rk4Kernel.geometry` call): sin q2, cos q2, M11, −∂M11/∂q2 and, with the linkage,
    the torque arm r (m), r² and dr/dq2 (None for the ideal drive)."""

    s2: np.ndarray
    c2: np.ndarray
    m11: Any
    dm: Any
    r: Any
    rr: Any
    dr: Any


class HullTerms(NamedTuple):
    """Hull-only parts of the derivative at one hull time: ψ̇, ψ̈ and the elevation's
    G2 = gc·cos q2 − gs·sin q2 (= m2·l·(g + a_z)·cos(q2 + θ) − spring·cos q2) and
    m22_th_dd_td2 = M22·θ̈ + τd2. Floats for a shared hull, (N,) arrays per plant."""

    psi_d: Any
    psi_dd: Any
    gc: Any
    gs: Any
    m22_th_dd_td2: Any


class Rk4Kernel:
    """RK4 of N plants of one model structure on a stacked state array.

    Parameters
    ----------
    k : Coefficients
        :func:`plant.dynamics.coefficients` of each plant, stacked: every field an (N,)
        array (fields equal over the batch are turned into floats here).
    fl : Flags
        The model structure, common to all plants.
    """

    def __init__(self, k: Coefficients, fl: Flags) -> None:
        self.n = n = int(np.asarray(k.m11_0).size)
        self.flags = fl
        self.m = m = 3 if fl.backlash else 2
        self.rows = 2 * m
        self.u = u = Coefficients(*(uniform(col) for col in k))
        self._fv = _pair(k.fv1, k.fv2)
        self._fc = _pair(k.fc1, k.fc2)
        self._fsc = _pair(k.fsc1, k.fsc2)
        self._ive = _pair(k.ive1, k.ive2)
        self._nivs2 = -(_pair(k.ivs1, k.ivs2) ** 2)
        self._den2 = u.c + u.jm2  # ideal drive: M22 + Jm2
        self._c2x2 = 2.0 * u.c  # geometry: the constants of M's slope and of the torque arm
        self._ab = u.la * u.lb
        self._m2ab = -2.0 * self._ab
        self._aabb = u.la * u.la + u.lb * u.lb
        self._eq = not np.all(np.asarray(k.eq_spring) == 0.0)
        # τd1 folded into T1 when the drive is rigid (with backlash it acts on the turret)
        no_td1 = fl.backlash or (isinstance(u.td1, float) and u.td1 == 0.0)
        self._td1_in_t1 = None if no_td1 else u.td1
        # scratch (never handed out)
        for name in ("s2", "c2", "m11", "dm", "sp", "cp", "il", "r", "rr", "dr", "p1", "dp", "t",
                     "n1", "n2"):
            setattr(self, "_" + name, np.empty(n))
        for name in ("ww", "ex", "th", "fr"):
            setattr(self, "_" + name, np.empty((2, n)))
        self._K = np.empty((self.rows, n))
        self._acc = np.empty((self.rows, n))
        self._Ys = np.empty((self.rows, n))

    # ---------------------------------------------------------------------------------------
    def geometry(self, q2: np.ndarray) -> Geometry:
        """sin q2, cos q2, M(q) and (linkage) the torque arm of every plant at q2 (rad).

        Perf copies, in place into scratch arrays, of :func:`plant.dynamics.mass_entries_cos`
        (M11), :func:`plant.dynamics.mass_slope` (−∂M11/∂q2) and
        :func:`plant.actuators.torque_arm_sc` (r, dr/dq2): calling those functions on the
        arrays allocates a temporary per operation, which cost 3 % (M) and 2 % (arm) of the
        plant-steps/s of a 1000-plant road run (CPU time on the 2-core dev machine, best of
        7 passes, 5 runs each). ``test_kernel_geometry_equals_shared_functions`` holds them
        equal.
        """
        u = self.u
        s2, c2 = np.sin(q2, out=self._s2), np.cos(q2, out=self._c2)
        m11 = np.multiply(c2, u.c, out=self._m11)  # M11 = m11_0 + cos q2·(b + c·cos q2)
        m11 += u.b
        m11 *= c2
        m11 += u.m11_0
        dm = np.multiply(c2, self._c2x2, out=self._dm)  # −∂M11/∂q2 = sin q2·(b + 2c·cos q2)
        dm += u.b
        dm *= s2
        if not self.flags.linkage:
            return Geometry(s2, c2, m11, dm, None, None, None)
        t = self._t
        sp = np.multiply(s2, u.cphi0, out=self._sp)  # sin φ, φ = φ0 + q2
        sp += np.multiply(c2, u.sphi0, out=t)
        cp = np.multiply(c2, u.cphi0, out=self._cp)  # cos φ
        cp -= np.multiply(s2, u.sphi0, out=t)
        il = np.multiply(cp, self._m2ab, out=self._il)  # 1/L, L = √(a² + b² − 2ab·cos φ)
        il += self._aabb
        np.sqrt(il, out=il)
        np.divide(1.0, il, out=il)
        r = np.multiply(sp, self._ab, out=self._r)  # r = ab·sin φ / L
        r *= il
        rr = np.multiply(r, r, out=self._rr)
        dr = np.multiply(cp, self._ab, out=self._dr)  # dr/dq2 = (ab·cos φ − r²)/L
        dr -= rr
        dr *= il
        return Geometry(s2, c2, m11, dm, r, rr, dr)

    def hull_terms(self, H: Any) -> HullTerms:
        """:class:`HullTerms` of hull inputs H = (ψ, ψ̇, ψ̈, θ, θ̇, θ̈, a_z): seven floats
        (shared hull) or a (7, N) array (one hull per plant)."""
        u = self.u
        trig: Any = np if isinstance(H, np.ndarray) else math
        th = H[3]
        g = u.grav_mass * (H[6] + u.g)
        gc = g * trig.cos(th)
        if self._eq:
            gc = gc - u.eq_spring
        return HullTerms(H[1], H[2], gc, g * trig.sin(th), u.c * H[5] + u.td2)

    # ---------------------------------------------------------------------------------------
    def _accel(self, Y: np.ndarray, geo: Geometry, T1: Any, T2: Any, P: HullTerms,
               K: np.ndarray) -> None:
        """dY/dt of the stacked state into K: :func:`plant.dynamics.derivative`, fused.
        ``geo`` is the geometry of Y[1]; T1 = k1·Tm1 (− τd1 without backlash), T2 = k2·Tm2."""
        u, m, fl = self.u, self.m, self.flags
        s2, c2, m11, dm, r, rr, dr = geo
        psi_d, psi_dd, gc, gs, m22_th_dd_td2 = P
        w = Y[m:m + 2]
        w1, w2 = Y[m], Y[m + 1]
        t = self._t
        p1 = np.add(w1, psi_d, out=self._p1)  # inertial azimuth rate
        dp = np.multiply(dm, p1, out=self._dp)
        # Stribeck friction of both axes as one (2, N) block (plant.dynamics.stribeck)
        ww = np.multiply(w, w, out=self._ww)
        ex = np.multiply(ww, self._nivs2, out=self._ex)
        np.exp(ex, out=ex)
        ex *= self._fsc
        ex += self._fc
        th = np.multiply(w, self._ive, out=self._th)
        np.tanh(th, out=th)
        ex *= th
        fr = np.multiply(w, self._fv, out=self._fr)
        fr += ex
        # elevation: (τ2 − M22·θ̈ − τd2 − ½·dp·p1 − ½J'r2·q̇2² − G2 − F2) / (M22 + Jr2)
        n2 = np.multiply(s2, gs, out=self._n2)
        n2 -= np.multiply(c2, gc, out=t)
        n2 -= m22_th_dd_td2
        np.multiply(dp, p1, out=t)
        t *= 0.5
        n2 -= t
        n2 -= fr[1]
        if fl.linkage:
            n2 += np.multiply(r, T2, out=t)
            np.multiply(r, dr, out=t)
            t *= ww[1]
            t *= u.jm2
            n2 -= t
            den = np.multiply(rr, u.jm2, out=t)
            den += u.c
            np.divide(n2, den, out=K[m + 1])
        else:
            n2 += T2
            np.divide(n2, self._den2, out=K[m + 1])
        # azimuth: (τ1 − M11·ψ̈ + dp·q̇2 − F1 − τd1) / (M11 + Jr1)
        # (with backlash the shaft torque replaces τ1 and the rotor is a separate body)
        n1 = np.multiply(m11, psi_dd, out=self._n1)
        if fl.backlash:
            dz = dead_zone(Y[2] - Y[0], u.alpha)
            shaft = u.ks * dz + u.cs * (Y[5] - w1) * (dz != 0.0)
            np.subtract(shaft, n1, out=n1)
        else:
            np.subtract(T1, n1, out=n1)
        n1 += np.multiply(dp, w2, out=t)
        n1 -= fr[0]
        if fl.backlash:
            n1 -= u.td1
            np.divide(n1, m11, out=K[m])
            np.divide(T1 - shaft, u.jr1, out=K[m + 2])
        else:
            np.divide(n1, np.add(m11, u.jr1, out=t), out=K[m])
        K[:m] = Y[m:]

    def _joint_torques(self, tm1: Any, tm2: Any) -> tuple[Any, Any]:
        """(T1, T2) of :meth:`_accel` from the lagged motor torques."""
        u = self.u
        if self._td1_in_t1 is None:
            return tm1 * u.k1, tm2 * u.k2
        return tm1 * u.k1 - self._td1_in_t1, tm2 * u.k2

    def derivative(self, Y: np.ndarray, tm1: Any, tm2: Any, H: Any) -> np.ndarray:
        """dY/dt of the stacked state Y at the lagged motor torques tm1, tm2 (N·m) and hull
        inputs H (as :meth:`hull_terms`): a new (2m, N) array. For tests and analysis; the
        step does not go through it."""
        K = np.empty((self.rows, self.n))
        T1, T2 = self._joint_torques(tm1, tm2)
        self._accel(Y, self.geometry(Y[1]), T1, T2, self.hull_terms(H), K)
        return K

    def step(self, h: float, Y0: np.ndarray, geo0: Geometry,
             tm1: tuple[Any, Any, Any], tm2: tuple[Any, Any, Any],
             P0: HullTerms, Ph: HullTerms, Pf: HullTerms) -> np.ndarray:
        """One classical RK4 step of h (s) from Y0: the new stacked state (a new array).

        ``geo0`` is :meth:`geometry` of Y0[1] (the caller has it for the force limit),
        ``tm1``/``tm2`` the lagged motor torques at t, t + h/2, t + h
        (:func:`plant.actuators.lag_stages`), ``P0/Ph/Pf`` :meth:`hull_terms` at those times.
        """
        K, acc, Ys = self._K, self._acc, self._Ys
        T = [self._joint_torques(a, b) for a, b in zip(tm1, tm2, strict=True)]
        hh = 0.5 * h
        self._accel(Y0, geo0, T[0][0], T[0][1], P0, K)
        np.copyto(acc, K)
        for _ in range(2):  # stages 2 and 3, at the half step, weight 2 each
            np.multiply(K, hh, out=Ys)
            Ys += Y0
            self._accel(Ys, self.geometry(Ys[1]), T[1][0], T[1][1], Ph, K)
            acc += K
            acc += K
        np.multiply(K, h, out=Ys)
        Ys += Y0
        self._accel(Ys, self.geometry(Ys[1]), T[2][0], T[2][1], Pf, K)
        acc += K
        Y = np.multiply(acc, h / 6.0)
        Y += Y0
        return Y
