"""The real-time plant: state, fixed-step RK4, actuators, end stops and sensors.

Everything in :meth:`Plant.step` runs on Python floats with ``math``: no numpy in the hot
path. Hull inputs are linearly interpolated at the RK4 stage times; the torque demand is
held over the tick and passed through the exact solution of the current-loop lag.
"""

from __future__ import annotations

import math
import random
from dataclasses import dataclass

from plant.actuators import (
    az_demand,
    el_demand,
    el_torque_per_motor_torque,
    lag_decay,
    lag_stages,
    torque_arm,
)
from plant.dynamics import applied_torques, coefficients, end_stop, flags, rk4_step
from plant.excitation import HullMotion
from plant.params import PlantParams
from plant.sensors import quantise


@dataclass(frozen=True)
class Measurement:
    """What the stabilizer's sensors report at tick k (state at t = k·dt).

    Encoders: relative angles, quantised to 2π/2^bits (ideal when bits = 0). Gyros: inertial
    rates q̇ + ḣ plus bias plus white noise.
    """

    tick: int
    t_s: float
    q_az_rad: float
    q_el_rad: float
    omega_az_rad_s: float
    omega_el_rad_s: float


@dataclass(frozen=True)
class PlantTruth:
    """The true state at tick k, for recording and scoring (never for the controller)."""

    tick: int
    t_s: float
    q_az_rad: float  # relative angles
    q_el_rad: float
    dq_az_rad_s: float  # relative rates
    dq_el_rad_s: float
    theta_az_rad: float  # inertial angles q + h
    theta_el_rad: float
    omega_az_rad_s: float  # inertial rates q̇ + ḣ
    omega_el_rad_s: float
    hull_yaw_rad: float
    hull_pitch_rad: float
    tau_az_nm: float  # applied joint torques (after limits and lag; shaft torque w/ backlash)
    tau_el_nm: float
    tau_cmd_az_nm: float  # last commanded joint torques
    tau_cmd_el_nm: float
    saturated_az: bool  # the last command hit a limit
    saturated_el: bool
    at_end_stop: bool  # elevation against a hard stop after the last tick
    motor_az_rad: float  # joint-referred azimuth motor angle (= q_az_rad without backlash)


def interp_index(t_s: float, t0_s: float, inv_dt: float, last: int) -> tuple[int, float]:
    """Sample index i and fraction f in [0, 1] for linear interpolation at ``t_s`` between
    samples i and i+1 of a grid starting at ``t0_s`` with ``last`` + 1 samples; ends held."""
    x = (t_s - t0_s) * inv_dt
    if x <= 0.0:
        return 0, 0.0
    if x >= last:
        return last - 1, 1.0
    i = int(x)
    return i, x - i


class HullSampler:
    """Hull inputs (ψ, ψ̇, ψ̈, θ, θ̇, θ̈, a_z) at any time: linear interpolation between the
    samples of a :class:`HullMotion`, ends held; all zeros without one. Plain floats.

    The columns stay the motion's numpy arrays (8 bytes a sample); the samples being read
    are copied to Python lists :data:`CHUNK` at a time, so the per-tick path indexes lists
    (one interpolation from a memoryview took 0.85 us against 0.52 us from lists, measured
    on this machine) while the memory does not grow with the motion's length (the seven
    whole columns as lists took 32+ bytes a sample: ~0.8 GB for an hour at 1 kHz). The
    window check costs ~0.3 us a call (2.66 against 2.34 us, best of 10 on a loaded
    machine), ~1 % of a replay's tick.
    """

    _ZERO = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    CHUNK = 4096  # samples per cached window

    def __init__(self, excitation: HullMotion | None) -> None:
        self.excitation = excitation
        if excitation is None:
            return
        if len(excitation.t_s) < 2:
            raise ValueError("excitation needs at least two samples")
        e = excitation
        self._arrays = (e.yaw_rad, e.yaw_rate_rad_s, e.yaw_acc_rad_s2, e.pitch_rad,
                        e.pitch_rate_rad_s, e.pitch_acc_rad_s2, e.accel_z_m_s2)
        self._t0 = float(e.t_s[0])
        self._inv_dt = 1.0 / e.dt_s
        self._last = len(e.t_s) - 1
        self._fill(0)

    def _fill(self, i: int) -> None:
        """Cache samples i .. i + CHUNK (and the one after, for the interpolation)."""
        hi = min(i + self.CHUNK + 1, self._last + 1)
        self._cols = tuple(a[i:hi].tolist() for a in self._arrays)
        self._lo = i
        self._span = hi - i - 1  # cached k with k + 1 cached too: 0 .. span - 1

    def at(self, t_s: float) -> tuple[float, ...]:
        if self.excitation is None:
            return self._ZERO
        i, f = interp_index(t_s, self._t0, self._inv_dt, self._last)
        k = i - self._lo
        if not 0 <= k < self._span:
            self._fill(i)
            k = 0
        c0, c1, c2, c3, c4, c5, c6 = self._cols
        j = k + 1
        return (c0[k] + f * (c0[j] - c0[k]), c1[k] + f * (c1[j] - c1[k]),
                c2[k] + f * (c2[j] - c2[k]), c3[k] + f * (c3[j] - c3[k]),
                c4[k] + f * (c4[j] - c4[k]), c5[k] + f * (c5[j] - c5[k]),
                c6[k] + f * (c6[j] - c6[k]))


class Plant:
    """Turret azimuth + gun elevation of Eq. 1 with actuators, hull motion and sensors.

    Parameters
    ----------
    params : PlantParams
    dt_s : float
        Fixed integration step, s.
    excitation : HullMotion or None
        Hull motion (inertial yaw, pitch, vertical acceleration); None is a still hull.
        Beyond its end the last sample is held.
    seed : int
        Seed of the gyro noise, combined with ``params.sensors.seed``.
    """

    def __init__(self, params: PlantParams, dt_s: float = 1e-3,
                 excitation: HullMotion | None = None, seed: int = 0) -> None:
        if not dt_s > 0 or not math.isfinite(dt_s):
            raise ValueError(f"dt_s must be > 0 and finite, got {dt_s!r}")
        self.params = params
        self.dt_s = float(dt_s)
        self.excitation = excitation
        self.seed = seed
        self._k = coefficients(params)
        self._fl = flags(params)
        az, el = params.actuator.az, params.actuator.el
        self._d1_half = lag_decay(0.5 * dt_s, az.lag_s)
        self._d1_full = lag_decay(dt_s, az.lag_s)
        self._d2_half = lag_decay(0.5 * dt_s, el.lag_s)
        self._d2_full = lag_decay(dt_s, el.lag_s)
        # the actuators' constants, taken once (the per-tick path only does arithmetic)
        self._az_k1 = az.gear_ratio * az.efficiency
        self._az_tmax = az.motor_torque_max_nm
        lk = el.linkage
        self._el_link = None if lk is None else (lk.a_m, lk.b_m, lk.phi0_rad)
        self._el_k2 = el_torque_per_motor_torque(el)
        self._el_fmax = math.inf if lk is None else el.force_max_n
        self._el_tmax = el.motor_torque_max_nm
        self._el_min = params.travel.el_min_rad
        self._el_max = params.travel.el_max_rad
        s = params.sensors
        self._lsb = (s.az.encoder_lsb_rad, s.el.encoder_lsb_rad)
        self._gyro = (s.az.gyro_bias_rad_s, s.az.gyro_noise_std_rad_s,
                      s.el.gyro_bias_rad_s, s.el.gyro_noise_std_rad_s)
        self._hull = HullSampler(excitation)
        self.reset()

    # ---------------------------------------------------------------------------------------
    def reset(self, q_az_rad: float = 0.0, q_el_rad: float = 0.0,
              dq_az_rad_s: float = 0.0, dq_el_rad_s: float = 0.0) -> None:
        """Back to tick 0 at (q_az_rad, q_el_rad) with relative rates (dq_az_rad_s,
        dq_el_rad_s) (default at rest), zero torque, counters cleared. The azimuth motor side
        starts at the turret angle and rate (backlash gap centred)."""
        self.tick = 0
        self.t_s = 0.0
        self._q1, self._q2 = float(q_az_rad), float(q_el_rad)
        self._w1, self._w2 = float(dq_az_rad_s), float(dq_el_rad_s)
        self._qm, self._wm = self._q1, self._w1  # motor side (backlash only)
        self._tm1 = self._tm2 = 0.0  # lagged motor torques
        self._cmd = (0.0, 0.0)
        self._sat = (False, False)
        self._stop = False
        self.saturations_az = 0
        self.saturations_el = 0
        self.end_stop_hits = 0
        self._rng = random.Random(f"{self.params.sensors.seed}:{self.seed}")
        self._hull_now = self._hull.at(0.0)
        self._draw_noise()

    @property
    def saturations(self) -> int:
        """Ticks whose command hit a limit, both axes."""
        return self.saturations_az + self.saturations_el

    def _draw_noise(self) -> None:
        b1, s1, b2, s2 = self._gyro
        g = self._rng.gauss
        self._noise = (b1 + (g(0.0, s1) if s1 > 0 else 0.0), b2 + (g(0.0, s2) if s2 > 0 else 0.0))

    # ---------------------------------------------------------------------------------------
    def step(self, tau_cmd_az_nm: float, tau_cmd_el_nm: float) -> None:
        """Advance one tick of dt_s with the joint-side torque commands held (RK4)."""
        u1, sat1 = az_demand(math, tau_cmd_az_nm, self._az_k1, self._az_tmax)
        lk = self._el_link
        r = None if lk is None else torque_arm(math, self._q2, lk[0], lk[1], lk[2])[0]
        u2, sat2 = el_demand(math, tau_cmd_el_nm, r, self._el_k2, self._el_fmax, self._el_tmax)
        self._cmd = (float(tau_cmd_az_nm), float(tau_cmd_el_nm))
        self._sat = (sat1, sat2)
        self.saturations_az += sat1
        self.saturations_el += sat2

        h = self.dt_s
        k, fl = self._k, self._fl
        tm1_0, tm1_h, tm1_f = lag_stages(math, self._tm1, u1, self._d1_half, self._d1_full)
        tm2_0, tm2_h, tm2_f = lag_stages(math, self._tm2, u2, self._d2_half, self._d2_full)
        H0 = self._hull_now
        Hh = self._hull.at(self.t_s + 0.5 * h)
        Hf = self._hull.at(self.t_s + h)

        q1, q2, w1, w2, qm, wm = rk4_step(
            math, k, fl, h, self._q1, self._q2, self._w1, self._w2, self._qm, self._wm,
            (tm1_0, tm2_0), (tm1_h, tm2_h), (tm1_f, tm2_f), H0, Hh, Hf)

        q2, w2, stop = end_stop(math, q2, w2, self._el_min, self._el_max)
        if stop and not self._stop:
            self.end_stop_hits += 1
        self._stop = stop

        self._q1, self._q2, self._w1, self._w2, self._qm, self._wm = q1, q2, w1, w2, qm, wm
        self._tm1, self._tm2 = tm1_f, tm2_f
        self._hull_now = Hf
        self.tick += 1
        self.t_s = self.tick * h
        self._draw_noise()

    # ---------------------------------------------------------------------------------------
    def measure(self) -> Measurement:
        """Encoder angles (relative, quantised) and gyro rates (inertial, noisy) now."""
        H = self._hull_now
        n1, n2 = self._noise
        return Measurement(
            tick=self.tick, t_s=self.t_s,
            q_az_rad=quantise(math, self._q1, self._lsb[0]),
            q_el_rad=quantise(math, self._q2, self._lsb[1]),
            omega_az_rad_s=self._w1 + H[1] + n1,
            omega_el_rad_s=self._w2 + H[4] + n2,
        )

    def applied_torques(self) -> tuple[float, float]:
        """Joint torques the actuators apply now (after limits and lag), N·m."""
        return applied_torques(math, self._k, self._fl, self._q1, self._q2, self._w1, self._qm,
                               self._wm, self._tm1, self._tm2)

    def truth(self) -> PlantTruth:
        H = self._hull_now
        tau1, tau2 = self.applied_torques()
        return PlantTruth(
            tick=self.tick, t_s=self.t_s,
            q_az_rad=self._q1, q_el_rad=self._q2,
            dq_az_rad_s=self._w1, dq_el_rad_s=self._w2,
            theta_az_rad=self._q1 + H[0], theta_el_rad=self._q2 + H[3],
            omega_az_rad_s=self._w1 + H[1], omega_el_rad_s=self._w2 + H[4],
            hull_yaw_rad=H[0], hull_pitch_rad=H[3],
            tau_az_nm=tau1, tau_el_nm=tau2,
            tau_cmd_az_nm=self._cmd[0], tau_cmd_el_nm=self._cmd[1],
            saturated_az=self._sat[0], saturated_el=self._sat[1],
            at_end_stop=self._stop, motor_az_rad=self._qm,
        )
