"""N plants stepped at once on numpy arrays, for Monte-Carlo runs and parameter spreads.

The physics is :func:`plant.dynamics.rk4_step` / :func:`plant.dynamics.derivative`, the very
functions :class:`plant.Plant` runs on floats, here with ``xp = numpy`` and one array element
per plant. Parameters may differ per plant (masses, friction, actuators, …) but the model
structure may not (backlash on/off, cylinder linkage or ideal drive). All plants see the
same hull motion. Gyro noise comes from a numpy generator, so it is not the same sequence as
a scalar Plant's (the true states are identical).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from plant.actuators import lag_decay, torque_arm
from plant.dynamics import Coefficients, applied_torques, coefficients, flags, rk4_step
from plant.excitation import HullMotion
from plant.params import PlantParams
from plant.plant import HullSampler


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


class BatchPlant:
    """``N`` plants, one numpy state array each for q1, q2, q̇1, q̇2 (and the motor side).

    Parameters
    ----------
    params : PlantParams or sequence of PlantParams
        One set for all, or one per plant.
    n : int, optional
        Number of plants when ``params`` is a single set.
    dt_s, excitation, seed : as for :class:`plant.Plant`.
    """

    def __init__(self, params: PlantParams | Sequence[PlantParams], n: int | None = None,
                 dt_s: float = 1e-3, excitation: HullMotion | None = None, seed: int = 0) -> None:
        plist = [params] * (n or 1) if isinstance(params, PlantParams) else list(params)
        if not plist or (n is not None and len(plist) != n):
            raise ValueError(f"need n >= 1 plants matching the params, got n={n!r}, "
                             f"{len(plist)} params")
        fls = {flags(p) for p in plist}
        if len(fls) != 1:
            raise ValueError("all plants of a batch need the same model structure "
                             f"(backlash, linkage), got {sorted(fls)}")
        self.n = len(plist)
        self.params = plist
        self.dt_s = float(dt_s)
        self.seed = seed
        self._fl = fls.pop()
        ks = [coefficients(p) for p in plist]
        self._k = Coefficients(*(np.array(col, dtype=float) for col in zip(*ks, strict=True)))

        def arr(get):  # noqa: ANN001, ANN202 - small local helper
            return np.array([float(get(p)) for p in plist])

        self._tmax1 = arr(lambda p: p.actuator.az.motor_torque_max_nm)
        self._tmax2 = arr(lambda p: p.actuator.el.motor_torque_max_nm)
        self._fmax2 = arr(lambda p: p.actuator.el.force_max_n if self._fl.linkage else math.inf)
        self._d1 = [arr(lambda p, f=f: lag_decay(f * dt_s, p.actuator.az.lag_s)) for f in (.5, 1)]
        self._d2 = [arr(lambda p, f=f: lag_decay(f * dt_s, p.actuator.el.lag_s)) for f in (.5, 1)]
        self._lag1 = arr(lambda p: p.actuator.az.lag_s) > 0
        self._lag2 = arr(lambda p: p.actuator.el.lag_s) > 0
        self._el_min = arr(lambda p: p.travel.el_min_rad)
        self._el_max = arr(lambda p: p.travel.el_max_rad)
        self._lsb1 = arr(lambda p: p.sensors.az.encoder_lsb_rad)
        self._lsb2 = arr(lambda p: p.sensors.el.encoder_lsb_rad)
        self._gyro = [arr(lambda p: p.sensors.az.gyro_bias_rad_s),
                      arr(lambda p: p.sensors.az.gyro_noise_std_rad_s),
                      arr(lambda p: p.sensors.el.gyro_bias_rad_s),
                      arr(lambda p: p.sensors.el.gyro_noise_std_rad_s)]
        self._hull = HullSampler(excitation)
        self.reset()

    def reset(self, q_az_rad: float | np.ndarray = 0.0, q_el_rad: float | np.ndarray = 0.0,
              dq_az_rad_s: float | np.ndarray = 0.0, dq_el_rad_s: float | np.ndarray = 0.0,
              ) -> None:
        z = np.zeros(self.n)
        self.tick = 0
        self.t_s = 0.0
        self._q1, self._q2 = z + q_az_rad, z + q_el_rad
        self._w1, self._w2 = z + dq_az_rad_s, z + dq_el_rad_s
        self._qm, self._wm = self._q1.copy(), self._w1.copy()
        self._tm1, self._tm2 = z.copy(), z.copy()
        self._sat1 = self._sat2 = self._stop = np.zeros(self.n, dtype=bool)
        self.saturations_az = np.zeros(self.n, dtype=np.int64)
        self.saturations_el = np.zeros(self.n, dtype=np.int64)
        self.end_stop_hits = np.zeros(self.n, dtype=np.int64)
        self._rng = np.random.default_rng([self.seed, 0x5EED])
        self._hull_now = self._hull.at(0.0)
        self._draw_noise()

    def _draw_noise(self) -> None:
        b1, s1, b2, s2 = self._gyro
        e = self._rng.standard_normal((2, self.n))
        self._noise = (b1 + s1 * e[0], b2 + s2 * e[1])

    def step(self, tau_cmd_az_nm: float | np.ndarray, tau_cmd_el_nm: float | np.ndarray) -> None:
        """Advance all plants one tick; commands are scalars or arrays of shape (N,)."""
        k, fl, h = self._k, self._fl, self.dt_s
        tau1 = np.broadcast_to(np.asarray(tau_cmd_az_nm, dtype=float), (self.n,))
        tau2 = np.broadcast_to(np.asarray(tau_cmd_el_nm, dtype=float), (self.n,))
        # actuator demands (plant.actuators.az_motor_demand / el_motor_demand on arrays)
        d1 = tau1 / k.k1
        u1 = np.clip(d1, -self._tmax1, self._tmax1)
        if fl.linkage:
            r0, _ = torque_arm(np, self._q2, k.la, k.lb, k.phi0)
            force = tau2 / r0
            fc = np.clip(force, -self._fmax2, self._fmax2)
            d2 = fc / k.k2
            sat2 = (fc != force)
        else:
            d2 = tau2 / k.k2
            sat2 = np.zeros(self.n, dtype=bool)
        u2 = np.clip(d2, -self._tmax2, self._tmax2)
        self._sat1, self._sat2 = u1 != d1, sat2 | (u2 != d2)
        self.saturations_az += self._sat1
        self.saturations_el += self._sat2
        self._cmd = (tau1.copy(), tau2.copy())

        e1, e2 = self._tm1 - u1, self._tm2 - u2
        tm0 = (np.where(self._lag1, self._tm1, u1), np.where(self._lag2, self._tm2, u2))
        tmh = (u1 + e1 * self._d1[0], u2 + e2 * self._d2[0])
        tmf = (u1 + e1 * self._d1[1], u2 + e2 * self._d2[1])
        H0 = self._hull_now
        Hh = self._hull.at(self.t_s + 0.5 * h)
        Hf = self._hull.at(self.t_s + h)
        q1, q2, w1, w2, qm, wm = rk4_step(np, k, fl, h, self._q1, self._q2, self._w1,
                                          self._w2, self._qm, self._wm, tm0, tmh, tmf,
                                          H0, Hh, Hf)
        hi, lo = q2 > self._el_max, q2 < self._el_min
        q2 = np.where(hi, self._el_max, np.where(lo, self._el_min, q2))
        w2 = np.where((hi & (w2 > 0)) | (lo & (w2 < 0)), 0.0, w2)
        stop = hi | lo
        self.end_stop_hits += stop & ~self._stop
        self._stop = stop
        self._q1, self._q2, self._w1, self._w2, self._qm, self._wm = q1, q2, w1, w2, qm, wm
        self._tm1, self._tm2 = tmf
        self._hull_now = Hf
        self.tick += 1
        self.t_s = self.tick * h
        self._draw_noise()

    def measure(self) -> BatchMeasurement:
        H = self._hull_now

        def quant(x: np.ndarray, lsb: np.ndarray) -> np.ndarray:
            safe = np.where(lsb > 0, lsb, 1.0)
            return np.where(lsb > 0, np.floor(x / safe + 0.5) * safe, x)

        return BatchMeasurement(self.tick, self.t_s, quant(self._q1, self._lsb1),
                                quant(self._q2, self._lsb2), self._w1 + H[1] + self._noise[0],
                                self._w2 + H[4] + self._noise[1])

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
