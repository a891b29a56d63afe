"""N plants stepped at once on numpy arrays: the batch counterpart of :class:`plant.Plant`.

Per tick it does what ``Plant.step`` does, with the same functions on arrays: actuator
demands and limits (:func:`plant.actuators.az_demand` / :func:`~plant.actuators.el_demand`),
the exact current-loop lag (:func:`plant.actuators.lag_stages`), RK4 (the fused kernel
:class:`plant.batch.kernel.Rk4Kernel`, the one place the physics is copied), the end stops
(:func:`plant.dynamics.end_stop`) and the encoders (:func:`plant.sensors.quantise`).
Results equal N scalar Plants to rounding (tests/plant/test_plant_batch.py).

Parameters may differ per plant (masses, friction, actuators, …) but the model structure
may not (backlash on/off, cylinder linkage or ideal drive). The hull motion is either one
:class:`HullMotion` shared by all plants or one per plant (a sequence of N HullMotion or a
:class:`HullMotionBatch`, e.g. from :func:`plant.batch.road_hull_motions`), interpolated per
plant at the RK4 stages without a Python loop over plants. Gyro noise comes from a numpy
generator, so it is not the same sequence as a scalar Plant's (the true states are
identical). Arrays handed out (truth, measure) are never written afterwards.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from plant.actuators import az_demand, el_demand, lag_decay, lag_stages
from plant.batch.hull import HullMotionBatch
from plant.batch.kernel import Rk4Kernel, uniform
from plant.batch.native import NativePlantStep, native_available
from plant.dynamics import Coefficients, applied_torques, coefficients, end_stop, flags
from plant.excitation import HullMotion
from plant.params import PlantParams
from plant.plant import HullSampler
from plant.sensors import quantise


@dataclass(frozen=True)
class BatchMeasurement:
    """Sensor readings of all plants at one tick: the fields of :class:`plant.Measurement`,
    arrays of shape (N,)."""

    tick: int
    t_s: float
    q_az_rad: np.ndarray
    q_el_rad: np.ndarray
    omega_az_rad_s: np.ndarray
    omega_el_rad_s: np.ndarray


@dataclass(frozen=True)
class BatchTruth:
    """True state of all plants at one tick: the fields of :class:`plant.PlantTruth` (same
    names and meaning), arrays of shape (N,)."""

    tick: int
    t_s: float
    q_az_rad: np.ndarray  # relative angles
    q_el_rad: np.ndarray
    dq_az_rad_s: np.ndarray  # relative rates
    dq_el_rad_s: np.ndarray
    theta_az_rad: np.ndarray  # inertial angles q + h
    theta_el_rad: np.ndarray
    omega_az_rad_s: np.ndarray  # inertial rates q̇ + ḣ
    omega_el_rad_s: np.ndarray
    hull_yaw_rad: np.ndarray
    hull_pitch_rad: np.ndarray
    tau_az_nm: np.ndarray  # applied joint torques (after limits and lag)
    tau_el_nm: np.ndarray
    tau_cmd_az_nm: np.ndarray  # last commanded joint torques
    tau_cmd_el_nm: np.ndarray
    saturated_az: np.ndarray  # the last command hit a limit
    saturated_el: np.ndarray
    at_end_stop: np.ndarray  # elevation against a hard stop after the last tick
    motor_az_rad: np.ndarray  # joint-referred azimuth motor angle


#: the values of BatchPlant's ``kernel``
KERNELS = ("numpy", "c", "c-scalar", "auto")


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
    kernel : "numpy", "c", "c-scalar" or "auto"
        How a tick is computed: "numpy", the fused numpy :class:`Rk4Kernel` with the
        shared functions on arrays; "c", :class:`plant.batch.native.NativePlantStep` (the C
        copy of ``Plant.step``), eight (AVX-512) or four (AVX2) plants per vector where the
        CPU has it, else one at a time; "c-scalar", that C one plant at a time
        (bit-identical to the scalar plant). "auto" is "c" where a C compiler builds it,
        else "numpy".
    """

    def __init__(self, params: PlantParams | Sequence[PlantParams], n: int | None = None,
                 dt_s: float = 1e-3,
                 excitation: HullMotion | Sequence[HullMotion] | HullMotionBatch | None = None,
                 seed: int = 0, kernel: str = "numpy") -> None:
        if kernel not in KERNELS:
            raise ValueError(f"kernel must be one of {', '.join(KERNELS)}, got {kernel!r}")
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
        self._k = k = Coefficients(*(np.array(col, dtype=float)
                                     for col in zip(*(coefficients(p) for p in plist),
                                                    strict=True)))
        self._kernel = Rk4Kernel(k, fl)
        self._m = self._kernel.m

        def per_plant(get: Any) -> float | np.ndarray:  # one number of each plant
            return uniform([float(get(p)) for p in plist])

        # actuator limits and lag decays (plant.actuators.lag_decay of h/2 and h)
        self._tmax1 = per_plant(lambda p: p.actuator.az.motor_torque_max_nm)
        self._tmax2 = per_plant(lambda p: p.actuator.el.motor_torque_max_nm)
        self._fmax2 = per_plant(lambda p: p.actuator.el.force_max_n)
        self._d1 = tuple(per_plant(lambda p, f=f: lag_decay(f * dt_s, p.actuator.az.lag_s))
                         for f in (0.5, 1.0))
        self._d2 = tuple(per_plant(lambda p, f=f: lag_decay(f * dt_s, p.actuator.el.lag_s))
                         for f in (0.5, 1.0))
        self._el_min = per_plant(lambda p: p.travel.el_min_rad)
        self._el_max = per_plant(lambda p: p.travel.el_max_rad)
        self._lsb = (per_plant(lambda p: p.sensors.az.encoder_lsb_rad),
                     per_plant(lambda p: p.sensors.el.encoder_lsb_rad))
        self._gyro = (per_plant(lambda p: p.sensors.az.gyro_bias_rad_s),
                      per_plant(lambda p: p.sensors.az.gyro_noise_std_rad_s),
                      per_plant(lambda p: p.sensors.el.gyro_bias_rad_s),
                      per_plant(lambda p: p.sensors.el.gyro_noise_std_rad_s))
        self._noise_draw = np.empty((2, N))
        # no gyro noise anywhere (e.g. hil sweep adds its own): no draw per tick (b + 0·e = b)
        self._noisy = any(np.any(np.asarray(self._gyro[j]) > 0.0) for j in (1, 3))
        self._gyro_ideal = not self._noisy and all(np.all(np.asarray(self._gyro[j]) == 0.0)
                                                   for j in (0, 2))
        self._native: NativePlantStep | None = None
        if kernel in ("c", "c-scalar") or (kernel == "auto" and native_available()):
            act = dict(tmax1=self._tmax1, tmax2=self._tmax2, fmax2=self._fmax2,
                       d1h=self._d1[0], d1f=self._d1[1], d2h=self._d2[0], d2f=self._d2[1],
                       el_min=self._el_min, el_max=self._el_max, lsb1=self._lsb[0],
                       lsb2=self._lsb[1])
            self._native = NativePlantStep(k, fl, act, 1 if kernel == "c-scalar" else None)
        self.kernel = "numpy" if self._native is None else (
            "c-scalar" if self._native.lanes == 1 else "c")
        # hull motion: HullSampler (floats, shared) or HullMotionBatch ((7, N), per plant)
        self._hull: HullSampler | HullMotionBatch
        if excitation is None or isinstance(excitation, HullMotion):
            self._hull = HullSampler(excitation)
            self.excitation = excitation
        else:
            hb = (excitation if isinstance(excitation, HullMotionBatch)
                  else HullMotionBatch.from_motions(excitation))
            if hb.n != N:
                raise ValueError(f"{hb.n} hull motions for {N} plants")
            self._hull = hb
            self.excitation = hb
        self.reset()

    # ---------------------------------------------------------------------------------------
    def reset(self, q_az_rad: float | np.ndarray = 0.0, q_el_rad: float | np.ndarray = 0.0,
              dq_az_rad_s: float | np.ndarray = 0.0, dq_el_rad_s: float | np.ndarray = 0.0,
              ) -> None:
        """As :meth:`plant.Plant.reset`, each argument a float or an (N,) array."""
        N, m = self.n, self._m
        self.tick = 0
        self.t_s = 0.0
        Y = np.zeros((2 * m, N))
        Y[0], Y[1], Y[m], Y[m + 1] = q_az_rad, q_el_rad, dq_az_rad_s, dq_el_rad_s
        if m == 3:
            Y[2], Y[5] = Y[0], Y[3]
        zero = np.zeros(N)
        zero.setflags(write=False)
        self._cmd = (zero, zero)
        if self._native is not None:  # the C kernel's blocks: state + torques, flags
            self._S, self._F, counts = self._native.blocks(Y)
            self._Y = self._S[:2 * m]
            self._tm1, self._tm2 = self._S[2 * m], self._S[2 * m + 1]
            self._sat1, self._sat2, self._stop = self._F
            self.saturations_az, self.saturations_el, self.end_stop_hits = counts
        else:
            self._Y = Y
            self._tm1, self._tm2 = np.zeros(N), np.zeros(N)
            no = np.zeros(N, dtype=bool)
            no.setflags(write=False)
            self._sat1 = self._sat2 = self._stop = no
            self.saturations_az = np.zeros(N, dtype=np.int64)
            self.saturations_el = np.zeros(N, dtype=np.int64)
            self.end_stop_hits = np.zeros(N, dtype=np.int64)
        self._rng = np.random.default_rng([self.seed, 0x5EED])
        self._hull_now = self._hull.at(0.0)
        self._P_now = self._kernel.hull_terms(self._hull_now)
        self._tau: tuple[np.ndarray, np.ndarray] | None = None  # C kernel: τ of the state
        self._meas: np.ndarray | None = None  # C kernel: the noise-free measurement
        self._hull_now_c = (self._hull_now if isinstance(self._hull_now, np.ndarray)
                            else np.array(self._hull_now))
        self._draw_noise()

    @property
    def saturations(self) -> np.ndarray:
        """Ticks whose command hit a limit, both axes, per plant."""
        return self.saturations_az + self.saturations_el

    def _draw_noise(self) -> None:
        if self._noisy or self.tick == 0:
            self._rng.standard_normal(out=self._noise_draw)
        self._noise = None  # b + σ·e formed when measured

    # ---------------------------------------------------------------------------------------
    def step(self, tau_cmd_az_nm: float | np.ndarray, tau_cmd_el_nm: float | np.ndarray) -> None:
        """Advance all plants one tick; commands are scalars or arrays of shape (N,)."""
        if self._native is not None:
            self._step_native(tau_cmd_az_nm, tau_cmd_el_nm)
            return
        kern, u, h, m = self._kernel, self._kernel.u, self.dt_s, self._m
        cmd1, cmd2 = np.empty(self.n), np.empty(self.n)
        cmd1[...], cmd2[...] = tau_cmd_az_nm, tau_cmd_el_nm  # copies (the caller may reuse)
        Y0 = self._Y
        geo = kern.geometry(Y0[1])  # stage 1's, and r(q2) at the tick's start
        u1, sat1 = az_demand(np, cmd1, u.k1, self._tmax1)
        u2, sat2 = el_demand(np, cmd2, geo.r, u.k2, self._fmax2, self._tmax2)
        self._cmd = (cmd1, cmd2)
        self._sat1, self._sat2 = sat1, sat2
        self.saturations_az += sat1
        self.saturations_el += sat2
        tm1 = lag_stages(np, self._tm1, u1, *self._d1)
        tm2 = lag_stages(np, self._tm2, u2, *self._d2)
        Hf = self._hull.at(self.t_s + h)
        Ph = kern.hull_terms(self._hull.at(self.t_s + 0.5 * h))
        Pf = kern.hull_terms(Hf)
        Y = kern.step(h, Y0, geo, tm1, tm2, self._P_now, Ph, Pf)
        q2, w2 = Y[1], Y[m + 1]
        q2_stop, w2_stop, stop = end_stop(np, q2, w2, self._el_min, self._el_max)
        if q2_stop is not q2:  # some plant against a stop
            Y[1], Y[m + 1] = q2_stop, w2_stop
            self.end_stop_hits += stop & ~self._stop
        self._stop = stop
        self._Y = Y
        self._tm1, self._tm2 = tm1[2], tm2[2]
        self._hull_now = Hf
        self._P_now = Pf
        self.tick += 1
        self.t_s = self.tick * h
        self._draw_noise()

    def _step_native(self, tau_cmd_az_nm: float | np.ndarray,
                     tau_cmd_el_nm: float | np.ndarray) -> None:
        """:meth:`step` on the C kernel: the same tick, one call for all plants."""
        assert self._native is not None
        h, rows = self.dt_s, 2 * self._m
        cmd = np.empty((2, self.n))
        cmd[0], cmd[1] = tau_cmd_az_nm, tau_cmd_el_nm  # copies (the caller may reuse)
        Hf = self._hull_array(self.t_s + h)
        S, F = self._native.step(h, self._S, self._F, cmd, self._hull_now_c,
                                 self._hull_array(self.t_s + 0.5 * h), Hf)
        self._S, self._F = S, F
        self._cmd = (cmd[0], cmd[1])
        self._sat1, self._sat2, self._stop = F
        self._Y = S[:rows]
        self._tm1, self._tm2 = S[rows], S[rows + 1]
        self._tau = (S[rows + 2], S[rows + 3])
        self._meas = S[rows + 4:rows + 8]
        self._hull_now = self._hull_now_c = Hf
        self.tick += 1
        self.t_s = self.tick * h
        self._draw_noise()

    def _hull_array(self, t_s: float) -> np.ndarray:
        """The hull inputs at ``t_s`` as the C kernel takes them: (7, N) or (7,) floats."""
        if isinstance(self._hull, HullMotionBatch):
            assert self._native is not None
            return self._native.hull_at(self._hull, t_s)
        return np.array(self._hull.at(t_s))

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
    def theta_az_rad(self) -> np.ndarray:
        """Inertial azimuth q1 + ψ of every plant now (cheap: no full :meth:`truth`)."""
        return self._Y[0] + self._hull_now[0]

    @property
    def theta_el_rad(self) -> np.ndarray:
        """Inertial elevation q2 + θ of every plant now (cheap: no full :meth:`truth`)."""
        return self._Y[1] + self._hull_now[3]

    def measure(self) -> BatchMeasurement:
        """As :meth:`plant.Plant.measure`, for every plant."""
        H = self._hull_now
        if self._noise is None:
            b1, s1, b2, s2 = self._gyro
            e = self._noise_draw
            self._noise = (b1 + s1 * e[0], b2 + s2 * e[1])
        if self._meas is not None:  # the C kernel's: the same operations, noise added here
            q1, q2, w1, w2 = self._meas
            if self._gyro_ideal:  # (q̇ + ḣ) + 0.0: the same numbers
                return BatchMeasurement(self.tick, self.t_s, q1, q2, w1, w2)
            return BatchMeasurement(self.tick, self.t_s, q1, q2, w1 + self._noise[0],
                                    w2 + self._noise[1])
        return BatchMeasurement(self.tick, self.t_s, quantise(np, self._q1, self._lsb[0]),
                                quantise(np, self._q2, self._lsb[1]),
                                self._w1 + H[1] + self._noise[0],
                                self._w2 + H[4] + self._noise[1])

    def applied_torques(self) -> tuple[np.ndarray, np.ndarray]:
        """Joint torques the actuators apply now, N·m (as Plant.applied_torques)."""
        if self._tau is not None:  # the C kernel's, of this state
            return self._tau
        return applied_torques(np, self._k, self._fl, self._q1, self._q2, self._w1, self._qm,
                               self._wm, self._tm1, self._tm2)

    def truth(self) -> BatchTruth:
        """As :meth:`plant.Plant.truth`, for every plant."""
        H = self._hull_now
        tau1, tau2 = self.applied_torques()
        yaw, pitch = (np.broadcast_to(np.asarray(x, dtype=float), (self.n,)) for x in
                      (H[0], H[3]))
        return BatchTruth(
            tick=self.tick, t_s=self.t_s, q_az_rad=self._q1, q_el_rad=self._q2,
            dq_az_rad_s=self._w1, dq_el_rad_s=self._w2,
            theta_az_rad=self._q1 + H[0], theta_el_rad=self._q2 + H[3],
            omega_az_rad_s=self._w1 + H[1], omega_el_rad_s=self._w2 + H[4],
            hull_yaw_rad=yaw, hull_pitch_rad=pitch,
            tau_az_nm=tau1, tau_el_nm=tau2,
            tau_cmd_az_nm=self._cmd[0], tau_cmd_el_nm=self._cmd[1],
            saturated_az=self._sat1, saturated_el=self._sat2,
            at_end_stop=self._stop, motor_az_rad=self._qm,
        )
