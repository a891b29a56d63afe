"""N plants stepped at once on numpy arrays, for Monte-Carlo runs and parameter spreads.

The physics is the one of :func:`plant.dynamics.derivative` / :func:`plant.dynamics.rk4_step`
(what :class:`plant.Plant` runs on floats), rewritten here as a fused numpy kernel: the
state is one (2m, N) array (q1, q2[, qm], q̇1, q̇2[, q̇m]; m = 3 with backlash) so the RK4
bookkeeping is a few operations on the whole stack, both friction axes run as one (2, N)
block, sin/cos of q2 and the torque arm are computed once per stage (the stage-1 ones also
serve the elevation force limit), hull-only terms once per hull time (t + h/2 serves stages
2 and 3, t + h is reused as the next tick's t), coefficients equal over the batch are plain
floats and structurally zero terms are skipped. Scratch arrays are preallocated; arrays
handed out (truth, measure) are never written afterwards. Results equal N scalar Plants
to rounding (tests/plant/test_plant_batch.py).

Parameters may differ per plant (masses, friction, actuators, …) but the model structure
may not (backlash on/off, cylinder linkage or ideal drive). The hull motion is either one
:class:`HullMotion` shared by all plants or one per plant (a sequence of N HullMotion or a
:class:`HullMotionBatch`, e.g. from :func:`road_hull_motions`), interpolated per plant at
the RK4 stages without a Python loop over plants. Gyro noise comes from a numpy generator,
so it is not the same sequence as a scalar Plant's (the true states are identical).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from plant.actuators import dead_zone, lag_decay
from plant.dynamics import Coefficients, applied_torques, coefficients, flags
from plant.excitation import HullMotion
from plant.params import PlantParams
from plant.plant import HullSampler, interp_index


@dataclass(frozen=True)
class BatchMeasurement:
    """Sensor readings of all plants at one tick (arrays of shape (N,))."""

    tick: int
    t_s: float
    q_az_rad: np.ndarray
    q_el_rad: np.ndarray
    omega_az_rad_s: np.ndarray
    omega_el_rad_s: np.ndarray


@dataclass(frozen=True)
class BatchTruth:
    """True state of all plants at one tick (arrays of shape (N,); see PlantTruth)."""

    tick: int
    t_s: float
    q_az_rad: np.ndarray
    q_el_rad: np.ndarray
    dq_az_rad_s: np.ndarray
    dq_el_rad_s: np.ndarray
    theta_az_rad: np.ndarray
    theta_el_rad: np.ndarray
    omega_az_rad_s: np.ndarray
    omega_el_rad_s: np.ndarray
    tau_az_nm: np.ndarray
    tau_el_nm: np.ndarray
    saturated_az: np.ndarray
    saturated_el: np.ndarray
    at_end_stop: np.ndarray
    motor_az_rad: np.ndarray


def spread_params(base: PlantParams, n: int, rel: float = 0.3, seed: int = 0) -> list[PlantParams]:
    """``n`` copies of ``base`` with masses, friction and rotor inertias each multiplied by
    an independent uniform factor in [1 − rel, 1 + rel]."""
    if not 0 <= rel < 1:
        raise ValueError(f"rel must be in [0, 1), got {rel!r}")
    rng = np.random.default_rng(seed)

    def f() -> float:
        return float(rng.uniform(1.0 - rel, 1.0 + rel))

    out = []
    for _ in range(n):
        body = dataclasses.replace(base.body, m1_kg=base.body.m1_kg * f(),
                                   m2_kg=base.body.m2_kg * f())
        fr = {}
        for ax in ("az", "el"):
            a = getattr(base.friction, ax)
            s = f()
            fr[ax] = dataclasses.replace(a, viscous_nm_s_rad=a.viscous_nm_s_rad * f(),
                                         coulomb_nm=a.coulomb_nm * s, static_nm=a.static_nm * s)
        act = base.actuator
        az = dataclasses.replace(act.az, rotor_inertia_kg_m2=act.az.rotor_inertia_kg_m2 * f())
        el = dataclasses.replace(act.el, rotor_inertia_kg_m2=act.el.rotor_inertia_kg_m2 * f())
        out.append(dataclasses.replace(
            base, body=body, friction=dataclasses.replace(base.friction, **fr),
            actuator=dataclasses.replace(act, az=az, el=el)))
    return out


_CHANNELS = ("yaw_rad", "yaw_rate_rad_s", "yaw_acc_rad_s2", "pitch_rad", "pitch_rate_rad_s",
             "pitch_acc_rad_s2", "accel_z_m_s2")


class HullMotionBatch:
    """N hull motions on one time grid, stacked: ``samples[j, c, i]`` is channel ``c``
    (the order of :class:`HullMotion`: ψ, ψ̇, ψ̈, θ, θ̇, θ̈, a_z) of plant ``i`` at ``t_s[j]``.

    The (T, 7, N) layout makes one time sample of all plants a contiguous block, which is
    what :class:`BatchPlant` interpolates each RK4 stage. The per-channel attributes
    (``pitch_rad`` …) are (N, T) views.
    """

    def __init__(self, t_s: np.ndarray, samples: np.ndarray) -> None:
        t = np.ascontiguousarray(t_s, dtype=float)
        s = np.ascontiguousarray(samples, dtype=float)
        if t.ndim != 1 or t.size < 2:
            raise ValueError(f"t_s must be 1-D with >= 2 samples, got shape {t.shape}")
        if s.ndim != 3 or s.shape[:2] != (t.size, 7) or s.shape[2] < 1:
            raise ValueError(f"samples must have shape (T={t.size}, 7, N>=1), got {s.shape}")
        if not np.all(np.diff(t) > 0) or not np.all(np.isfinite(s)):
            raise ValueError("t_s must be strictly increasing and the samples finite")
        t.setflags(write=False)
        s.setflags(write=False)
        self.t_s, self.samples = t, s

    @property
    def n(self) -> int:
        return self.samples.shape[2]

    def __len__(self) -> int:
        return self.n

    @property
    def dt_s(self) -> float:
        return float(self.t_s[1] - self.t_s[0])

    def __getattr__(self, name: str) -> np.ndarray:
        if name in _CHANNELS:
            return self.samples[:, _CHANNELS.index(name), :].T
        raise AttributeError(name)

    def motion(self, i: int) -> HullMotion:
        """Plant ``i``'s hull motion as a plain :class:`HullMotion` (for a scalar Plant)."""
        return HullMotion(self.t_s, *(self.samples[:, c, i] for c in range(7)))

    @classmethod
    def from_motions(cls, motions: Sequence[HullMotion]) -> HullMotionBatch:
        """Stack ``motions``; they must share start time and step. Shorter ones are padded
        with their last sample (a scalar Plant holds the last sample beyond the end too)."""
        ms = list(motions)
        if not ms:
            raise ValueError("need at least one HullMotion")
        ref = max(ms, key=lambda m: m.t_s.size)
        if ref.t_s.size < 2:
            raise ValueError("excitation needs at least two samples")
        t = ref.t_s
        out = np.empty((t.size, 7, len(ms)))
        for i, m in enumerate(ms):
            k = m.t_s.size
            if k < 2 or not np.allclose(m.t_s, t[:k], rtol=0.0, atol=1e-9 * ref.dt_s):
                raise ValueError(f"hull motion {i} is not on the time grid of the longest one "
                                 "(same start and step needed)")
            for c, name in enumerate(_CHANNELS):
                col = getattr(m, name)
                out[:k, c, i] = col
                out[k:, c, i] = col[-1]
        return cls(t, out)


def road_hull_motions(road_class: str, speed_kmh: float, duration_s: float, dt_s: float,
                      seeds: Sequence[int]) -> HullMotionBatch:
    """``plant.road.hull_motion(road_class, speed_kmh, duration_s, dt_s, seed)`` for every
    seed at once, as a :class:`HullMotionBatch` (equal to the one-by-one results to
    rounding).

    Grid, amplitudes, phases and the hull model are hull_motion's own
    (:func:`plant.road.hull_grid`, :func:`~plant.road.harmonics`,
    :func:`~plant.road.track_phases`, :func:`~plant.road.hull_spectra`), kept to the in-band
    harmonics; only the synthesis differs: the in-band harmonics are evaluated at the wanted
    samples as one real matrix product (T × 2K) @ (2K × 7N) instead of 7N inverse FFTs over
    the whole period, which is ~40 times cheaper for 1 s runs (1000 seeds, 1 s at 1 kHz,
    30 km/h: about 1 s).
    """
    from plant import road

    seeds = [int(s) for s in seeds]
    if not seeds:
        raise ValueError("need at least one seed")
    grid = road.hull_grid(road_class, speed_kmh, duration_s, dt_s)
    t = np.arange(grid.n_out) * dt_s
    if grid.speed_m_s == 0.0:
        return HullMotionBatch(t, np.zeros((grid.n_out, 7, len(seeds))))
    n_all, amp_all = road.harmonics(road_class, grid.length_m, grid.n_bins)
    band = np.flatnonzero(amp_all)  # in band: nonzero amplitude
    phase = np.empty((len(seeds), 3, band.size))
    for i, seed in enumerate(seeds):
        phase[i] = road.track_phases(seed, grid.n_bins)[:, band]
    spec = amp_all[band] * np.exp(1j * phase)  # (N, 3, K): common, left, right
    chans = np.stack(road.hull_spectra(n_all[band], spec[:, 0], spec[:, 1], spec[:, 2],
                                       grid.speed_m_s))  # (7, N, K)
    # out[j] = Σ_k Re(c_k·e^{2πi·k·j/n_points}): what hull_motion's inverse FFT gives in band
    n_points = grid.n_points
    kj = (band[:, None] * np.arange(grid.n_out)[None, :]) % n_points  # exact phase index
    ang = (2.0 * math.pi / n_points) * kj
    basis = np.concatenate([np.cos(ang), -np.sin(ang)]).T  # (T, 2K)
    coef = np.concatenate([chans.real, chans.imag], axis=2)  # (7, N, 2K)
    out = basis @ coef.reshape(-1, 2 * band.size).T  # (T, 7N)
    return HullMotionBatch(t, out.reshape(grid.n_out, 7, len(seeds)))


def _uniform(a: np.ndarray) -> float | np.ndarray:
    """A per-plant coefficient array as one float when all plants share the value."""
    a = np.asarray(a, dtype=float)
    return float(a[0]) if np.all(a == a[0]) else a


def _pair(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Stack az/el coefficients for the (2, N) friction block: (2, 1) when each is uniform."""
    ua, ub = _uniform(a), _uniform(b)
    if isinstance(ua, float) and isinstance(ub, float):
        return np.array([[ua], [ub]])
    return np.stack(np.broadcast_arrays(np.asarray(a, float), np.asarray(b, float)))


class _Scratch:
    """Preallocated work arrays of one batch (never handed out)."""

    def __init__(self, n: int, rows: int) -> None:
        for name in ("s2", "c2", "m11", "dm", "p1", "dp", "t", "n1", "n2", "sp", "cp", "il",
                     "r", "rr", "dr"):
            setattr(self, name, np.empty(n))
        for name in ("ww", "ex", "th", "fr"):
            setattr(self, name, np.empty((2, n)))
        self.K = np.empty((rows, n))
        self.acc = np.empty((rows, n))
        self.Ys = np.empty((rows, n))
        self.noise = np.empty((2, n))


class BatchPlant:
    """``N`` plants, one numpy state array for q1, q2, q̇1, q̇2 (and the motor side).

    Parameters
    ----------
    params : PlantParams or sequence of PlantParams
        One set for all, or one per plant.
    n : int, optional
        Number of plants when ``params`` is a single set.
    dt_s, seed : as for :class:`plant.Plant`.
    excitation : HullMotion, sequence of N HullMotion, HullMotionBatch or None
        One hull motion shared by all plants, or one per plant (same start and step).
    """

    def __init__(self, params: PlantParams | Sequence[PlantParams], n: int | None = None,
                 dt_s: float = 1e-3,
                 excitation: HullMotion | Sequence[HullMotion] | HullMotionBatch | None = None,
                 seed: int = 0) -> None:
        plist = [params] * (n or 1) if isinstance(params, PlantParams) else list(params)
        if not plist or (n is not None and len(plist) != n):
            raise ValueError(f"need n >= 1 plants matching the params, got n={n!r}, "
                             f"{len(plist)} params")
        fls = {flags(p) for p in plist}
        if len(fls) != 1:
            raise ValueError("all plants of a batch need the same model structure "
                             f"(backlash, linkage), got {sorted(fls)}")
        if not dt_s > 0 or not math.isfinite(dt_s):
            raise ValueError(f"dt_s must be > 0 and finite, got {dt_s!r}")
        self.n = N = len(plist)
        self.params = plist
        self.dt_s = float(dt_s)
        self.seed = seed
        self._fl = fl = fls.pop()
        ks = [coefficients(p) for p in plist]
        self._k = k = Coefficients(*(np.array(col, dtype=float)
                                     for col in zip(*ks, strict=True)))
        u = Coefficients(*(_uniform(col) for col in k))  # floats where uniform
        self._u = u
        self._m = m = 3 if fl.backlash else 2

        def arr(get):  # noqa: ANN001, ANN202 - small local helper
            return np.array([float(get(p)) for p in plist])

        # actuator limits and lag
        self._tmax1 = _uniform(arr(lambda p: p.actuator.az.motor_torque_max_nm))
        self._tmax2 = _uniform(arr(lambda p: p.actuator.el.motor_torque_max_nm))
        self._fmax2 = _uniform(arr(lambda p: p.actuator.el.force_max_n) if fl.linkage
                               else np.full(N, math.inf))
        lag1 = arr(lambda p: p.actuator.az.lag_s)
        lag2 = arr(lambda p: p.actuator.el.lag_s)
        self._d1 = [_uniform(arr(lambda p, f=f: lag_decay(f * dt_s, p.actuator.az.lag_s)))
                    for f in (.5, 1)]
        self._d2 = [_uniform(arr(lambda p, f=f: lag_decay(f * dt_s, p.actuator.el.lag_s)))
                    for f in (.5, 1)]
        # lag mode per axis: True all lagged, False none, else the mask (np.where)
        self._lag1 = True if np.all(lag1 > 0) else False if not np.any(lag1 > 0) else lag1 > 0
        self._lag2 = True if np.all(lag2 > 0) else False if not np.any(lag2 > 0) else lag2 > 0
        self._el_min = _uniform(arr(lambda p: p.travel.el_min_rad))
        self._el_max = _uniform(arr(lambda p: p.travel.el_max_rad))
        self._lsb = tuple(None if not np.any(a > 0) else _uniform(a) if np.all(a > 0) else a
                          for a in (arr(lambda p: p.sensors.az.encoder_lsb_rad),
                                    arr(lambda p: p.sensors.el.encoder_lsb_rad)))
        self._gyro = (_uniform(arr(lambda p: p.sensors.az.gyro_bias_rad_s)),
                      _uniform(arr(lambda p: p.sensors.az.gyro_noise_std_rad_s)),
                      _uniform(arr(lambda p: p.sensors.el.gyro_bias_rad_s)),
                      _uniform(arr(lambda p: p.sensors.el.gyro_noise_std_rad_s)))
        # derived coefficients of the kernel
        self._c2x2 = 2.0 * u.c
        self._ab = u.la * u.lb
        self._m2ab = -2.0 * self._ab
        self._aabb = u.la * u.la + u.lb * u.lb
        self._den2 = u.c + u.jm2  # ideal drive: M22 + Jm2
        self._fv = _pair(k.fv1, k.fv2)
        self._fc = _pair(k.fc1, k.fc2)
        self._fsc = _pair(k.fsc1, k.fsc2)
        self._ive = _pair(k.ive1, k.ive2)
        self._nivs2 = -(_pair(k.ivs1, k.ivs2) ** 2)
        self._eq = not np.all(k.eq_spring == 0.0)
        self._b = _Scratch(N, 2 * m)
        # hull motion
        if excitation is None or isinstance(excitation, HullMotion):
            self._hull = HullSampler(excitation)
            self._per_plant = False
            self.excitation = excitation
        else:
            hb = (excitation if isinstance(excitation, HullMotionBatch)
                  else HullMotionBatch.from_motions(excitation))
            if hb.n != N:
                raise ValueError(f"{hb.n} hull motions for {N} plants")
            self._per_plant = True
            self.excitation = hb
            self._S = hb.samples
            self._t0 = float(hb.t_s[0])
            self._inv_dt = 1.0 / hb.dt_s
            self._last = hb.t_s.size - 1
        self.reset()

    # ---------------------------------------------------------------------------------------
    def reset(self, q_az_rad: float | np.ndarray = 0.0, q_el_rad: float | np.ndarray = 0.0,
              dq_az_rad_s: float | np.ndarray = 0.0, dq_el_rad_s: float | np.ndarray = 0.0,
              ) -> None:
        N, m = self.n, self._m
        self.tick = 0
        self.t_s = 0.0
        Y = np.zeros((2 * m, N))
        Y[0], Y[1], Y[m], Y[m + 1] = q_az_rad, q_el_rad, dq_az_rad_s, dq_el_rad_s
        if m == 3:
            Y[2], Y[5] = Y[0], Y[3]
        self._Y = Y
        self._tm1, self._tm2 = np.zeros(N), np.zeros(N)
        self._no = np.zeros(N, dtype=bool)
        self._no.setflags(write=False)
        self._sat1 = self._sat2 = self._stop = self._no
        self.saturations_az = np.zeros(N, dtype=np.int64)
        self.saturations_el = np.zeros(N, dtype=np.int64)
        self.end_stop_hits = np.zeros(N, dtype=np.int64)
        self._rng = np.random.default_rng([self.seed, 0x5EED])
        self._hull_now = self._hull_at(0.0)
        self._P_now = self._hull_terms(self._hull_now)
        self._draw_noise()

    def _draw_noise(self) -> None:
        self._rng.standard_normal(out=self._b.noise)
        self._noise = None  # b + σ·e formed when measured

    # ---------------------------------------------------------------------------------------
    def _hull_at(self, t_s: float):  # noqa: ANN202 - (7,) floats or a (7, N) array
        """Hull inputs at t_s: HullSampler's floats (shared) or a (7, N) array, interpolated
        exactly as HullSampler does for each plant (per-plant excitation)."""
        if not self._per_plant:
            return self._hull.at(t_s)
        i, f = interp_index(t_s, self._t0, self._inv_dt, self._last)
        S = self._S
        if f == 0.0:
            return S[i]
        H = np.subtract(S[i + 1], S[i])
        H *= f
        H += S[i]
        return H

    def _hull_terms(self, H):  # noqa: ANN001, ANN202
        """Hull-only parts of the derivative: (ψ̇, ψ̈, Gc, Gs, M22·θ̈ + τd2) with the gravity
        term G2 = Gc·cos q2 − Gs·sin q2 (= m2·l·(g + a_z)·cos(q2 + θ) − spring·cos q2)."""
        u = self._u
        th = H[3]
        trig = np if self._per_plant else math
        G = u.grav_mass * (H[6] + u.g)
        Gc = G * trig.cos(th)
        if self._eq:
            Gc = Gc - u.eq_spring
        return H[1], H[2], Gc, G * trig.sin(th), u.c * H[5] + u.td2

    def _geometry(self, q2: np.ndarray) -> None:
        """sin q2, cos q2, M11, −∂M11/∂q2 and (linkage) the torque arm r, r², dr/dq2."""
        b, u = self._b, self._u
        s2, c2 = np.sin(q2, out=b.s2), np.cos(q2, out=b.c2)
        m11 = np.multiply(c2, u.c, out=b.m11)  # M11 = m11_0 + cos q2·(b + c·cos q2)
        m11 += u.b
        m11 *= c2
        m11 += u.m11_0
        dm = np.multiply(c2, self._c2x2, out=b.dm)  # b·sin q2 + c·sin 2q2
        dm += u.b
        dm *= s2
        if self._fl.linkage:  # plant.actuators.torque_arm_sc
            t = b.t
            sp = np.multiply(s2, u.cphi0, out=b.sp)
            sp += np.multiply(c2, u.sphi0, out=t)
            cp = np.multiply(c2, u.cphi0, out=b.cp)
            cp -= np.multiply(s2, u.sphi0, out=t)
            il = np.multiply(cp, self._m2ab, out=b.il)
            il += self._aabb
            np.sqrt(il, out=il)
            np.divide(1.0, il, out=il)
            r = np.multiply(sp, self._ab, out=b.r)
            r *= il
            rr = np.multiply(r, r, out=b.rr)
            dr = np.multiply(cp, self._ab, out=b.dr)
            dr -= rr
            dr *= il

    def _accel(self, Y: np.ndarray, T1, T2, P, K: np.ndarray) -> None:  # noqa: ANN001
        """dY/dt of the stacked state into K (plant.dynamics.derivative, fused); the
        geometry of Y[1] must be in the scratch arrays. T1 = k1·Tm1 (− τd1 without
        backlash), T2 = k2·Tm2; P from :meth:`_hull_terms`."""
        b, u, m = self._b, self._u, self._m
        w = Y[m:m + 2]
        w1, w2 = Y[m], Y[m + 1]
        psi_d, psi_dd, Gc, Gs, C2 = P
        t = b.t
        p1 = np.add(w1, psi_d, out=b.p1)  # inertial azimuth rate
        dp = np.multiply(b.dm, p1, out=b.dp)
        # Stribeck friction of both axes as one (2, N) block
        ww = np.multiply(w, w, out=b.ww)
        ex = np.multiply(ww, self._nivs2, out=b.ex)
        np.exp(ex, out=ex)
        ex *= self._fsc
        ex += self._fc
        th = np.multiply(w, self._ive, out=b.th)
        np.tanh(th, out=th)
        ex *= th
        fr = np.multiply(w, self._fv, out=b.fr)
        fr += ex
        # elevation: (τ2 − M22·θ̈ − τd2 − ½·dp·p1 − ½J'r2·q̇2² − G2 − F2) / (M22 + Jr2)
        n2 = np.multiply(b.s2, Gs, out=b.n2)
        n2 -= np.multiply(b.c2, Gc, out=t)
        n2 -= C2
        np.multiply(dp, p1, out=t)
        t *= 0.5
        n2 -= t
        n2 -= fr[1]
        if self._fl.linkage:
            n2 += np.multiply(b.r, T2, out=t)
            np.multiply(b.r, b.dr, out=t)
            t *= ww[1]
            t *= u.jm2
            n2 -= t
            den = np.multiply(b.rr, u.jm2, out=t)
            den += u.c
            np.divide(n2, den, out=K[m + 1])
        else:
            n2 += T2
            np.divide(n2, self._den2, out=K[m + 1])
        # azimuth: (τ1 − M11·ψ̈ + dp·q̇2 − F1 − τd1) / (M11 + Jr1)
        # (with backlash the shaft torque replaces τ1 and the rotor is a separate body)
        n1 = np.multiply(b.m11, psi_dd, out=b.n1)
        if self._fl.backlash:
            dz = dead_zone(Y[2] - Y[0], u.alpha)
            shaft = u.ks * dz + u.cs * (Y[5] - w1) * (dz != 0.0)
            np.subtract(shaft, n1, out=n1)
        else:
            np.subtract(T1, n1, out=n1)
        n1 += np.multiply(dp, w2, out=t)
        n1 -= fr[0]
        if self._fl.backlash:
            n1 -= u.td1
            np.divide(n1, b.m11, out=K[m])
            np.divide(T1 - shaft, u.jr1, out=K[m + 2])
        else:
            np.divide(n1, np.add(b.m11, u.jr1, out=t), out=K[m])
        K[:m] = Y[m:]

    # ---------------------------------------------------------------------------------------
    def step(self, tau_cmd_az_nm: float | np.ndarray, tau_cmd_el_nm: float | np.ndarray) -> None:
        """Advance all plants one tick; commands are scalars or arrays of shape (N,)."""
        u, fl, h, b, m = self._u, self._fl, self.dt_s, self._b, self._m
        N = self.n
        Y0 = self._Y
        self._geometry(Y0[1])  # also stage 1's
        # actuator demands (plant.actuators.az_motor_demand / el_motor_demand on arrays)
        d1 = np.divide(tau_cmd_az_nm, u.k1)
        if d1.shape != (N,):
            d1 = np.broadcast_to(d1, (N,)).copy()
        u1 = np.minimum(np.maximum(d1, -self._tmax1), self._tmax1)
        if fl.linkage:
            force = np.divide(tau_cmd_el_nm, b.r)
            fc = np.minimum(np.maximum(force, -self._fmax2), self._fmax2)
            d2 = fc / u.k2
            sat2 = fc != force
        else:
            d2 = np.divide(tau_cmd_el_nm, u.k2)
            if d2.shape != (N,):
                d2 = np.broadcast_to(d2, (N,)).copy()
            sat2 = None
        u2 = np.minimum(np.maximum(d2, -self._tmax2), self._tmax2)
        self._sat1 = u1 != d1
        self._sat2 = u2 != d2 if sat2 is None else sat2 | (u2 != d2)
        self.saturations_az += self._sat1
        self.saturations_el += self._sat2
        # exact lag solution at t, t + h/2, t + h
        e1, e2 = self._tm1 - u1, self._tm2 - u2
        tm1 = (self._lag_start(self._lag1, self._tm1, u1), u1 + e1 * self._d1[0],
               u1 + e1 * self._d1[1])
        tm2 = (self._lag_start(self._lag2, self._tm2, u2), u2 + e2 * self._d2[0],
               u2 + e2 * self._d2[1])
        off1 = 0.0 if fl.backlash else u.td1
        T1 = [x * u.k1 - off1 for x in tm1]
        T2 = [x * u.k2 for x in tm2]
        Hf = self._hull_at(self.t_s + h)
        Ph = self._hull_terms(self._hull_at(self.t_s + 0.5 * h))
        Pf = self._hull_terms(Hf)
        # classical RK4 on the stacked state
        K, acc, Ys = b.K, b.acc, b.Ys
        hh = 0.5 * h
        self._accel(Y0, T1[0], T2[0], self._P_now, K)
        np.copyto(acc, K)
        for _ in range(2):  # stages 2 and 3, at the half step, weight 2 each
            np.multiply(K, hh, out=Ys)
            Ys += Y0
            self._geometry(Ys[1])
            self._accel(Ys, T1[1], T2[1], Ph, K)
            acc += K
            acc += K
        np.multiply(K, h, out=Ys)
        Ys += Y0
        self._geometry(Ys[1])
        self._accel(Ys, T1[2], T2[2], Pf, K)
        acc += K
        Y = np.multiply(acc, h / 6.0)
        Y += Y0
        # hard end stops on the relative elevation: clamp, kill the outward velocity
        q2 = Y[1]
        hi, lo = q2 > self._el_max, q2 < self._el_min
        stop = hi | lo
        if stop.any():
            w2 = Y[m + 1]
            w2[(hi & (w2 > 0)) | (lo & (w2 < 0))] = 0.0
            np.copyto(q2, self._el_max, where=hi)
            np.copyto(q2, self._el_min, where=lo)
            self.end_stop_hits += stop & ~self._stop
            self._stop = stop
        else:
            self._stop = self._no
        self._Y = Y
        self._tm1, self._tm2 = tm1[2], tm2[2]
        self._hull_now = Hf
        self._P_now = Pf
        self.tick += 1
        self.t_s = self.tick * h
        self._draw_noise()

    @staticmethod
    def _lag_start(lag, tm: np.ndarray, u: np.ndarray) -> np.ndarray:  # noqa: ANN001
        if lag is True:
            return tm
        if lag is False:
            return u
        return np.where(lag, tm, u)

    # ---------------------------------------------------------------------------------------
    @property
    def _q1(self) -> np.ndarray:
        return self._Y[0]

    @property
    def _q2(self) -> np.ndarray:
        return self._Y[1]

    @property
    def _w1(self) -> np.ndarray:
        return self._Y[self._m]

    @property
    def _w2(self) -> np.ndarray:
        return self._Y[self._m + 1]

    @property
    def _qm(self) -> np.ndarray:
        return self._Y[2] if self._fl.backlash else self._Y[0]

    @property
    def _wm(self) -> np.ndarray:
        return self._Y[5] if self._fl.backlash else self._Y[self._m]

    @property
    def theta_el_rad(self) -> np.ndarray:
        """Inertial elevation q2 + θ of every plant now (cheap: no full :meth:`truth`)."""
        return self._Y[1] + self._hull_now[3]

    def measure(self) -> BatchMeasurement:
        H = self._hull_now
        if self._noise is None:
            b1, s1, b2, s2 = self._gyro
            e = self._b.noise
            self._noise = (b1 + s1 * e[0], b2 + s2 * e[1])

        return BatchMeasurement(self.tick, self.t_s, self._quant(self._q1, self._lsb[0]),
                                self._quant(self._q2, self._lsb[1]),
                                self._w1 + H[1] + self._noise[0],
                                self._w2 + H[4] + self._noise[1])

    @staticmethod
    def _quant(x: np.ndarray, lsb: float | np.ndarray | None) -> np.ndarray:
        """Mid-tread quantiser; lsb None: ideal encoders, array: mixed (0 = ideal)."""
        if lsb is None:
            return x
        if isinstance(lsb, float):
            y = np.divide(x, lsb)
            y += 0.5
            np.floor(y, out=y)
            y *= lsb
            return y
        safe = np.where(lsb > 0, lsb, 1.0)
        return np.where(lsb > 0, np.floor(x / safe + 0.5) * safe, x)

    def applied_torques(self) -> tuple[np.ndarray, np.ndarray]:
        """Joint torques the actuators apply now, N·m (as Plant.applied_torques)."""
        return applied_torques(np, self._k, self._fl, self._q1, self._q2, self._w1, self._qm,
                               self._wm, self._tm1, self._tm2)

    def truth(self) -> BatchTruth:
        H = self._hull_now
        tau1, tau2 = self.applied_torques()
        return BatchTruth(
            tick=self.tick, t_s=self.t_s, q_az_rad=self._q1, q_el_rad=self._q2,
            dq_az_rad_s=self._w1, dq_el_rad_s=self._w2,
            theta_az_rad=self._q1 + H[0], theta_el_rad=self._q2 + H[3],
            omega_az_rad_s=self._w1 + H[1], omega_el_rad_s=self._w2 + H[4],
            tau_az_nm=tau1, tau_el_nm=tau2, saturated_az=self._sat1, saturated_el=self._sat2,
            at_end_stop=self._stop, motor_az_rad=self._qm,
        )
