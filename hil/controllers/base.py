"""What every software controller shares: the interface, the references, the inertial estimate.

Units are SI throughout: angles in rad, rates in rad/s, torques in N·m (joint side, Eq. 1's
tau), time in s. Time is always passed in (``t_s``); nothing here reads a clock.

Axis 1 is azimuth (``az``), axis 2 is elevation (``el``); see docs/ARCHITECTURE.md.
"""

from __future__ import annotations

import abc
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np

__all__ = [
    "Controller",
    "ControllerError",
    "MeasurementLike",
    "Reference",
    "StepReference",
    "HoldReference",
    "InertialEstimator",
    "NominalModel",
]


@runtime_checkable
class MeasurementLike(Protocol):
    """Anything with encoder angles (relative, rad) and gyro rates (inertial, rad/s).

    ``plant.Measurement`` fits, and so does any object assembled from protocol frames.
    """

    q_az_rad: float
    q_el_rad: float
    omega_az_rad_s: float
    omega_el_rad_s: float


class ControllerError(ValueError):
    """A controller produced a torque that is not a finite number (it has failed)."""


class Controller(abc.ABC):
    """A hosted software controller: measurement in, joint-side torque demand out.

    Like python-can's ``BusABC.recv`` over ``_recv_internal``: :meth:`update` is concrete
    and does what every controller needs done to its output (refuse a non-finite torque,
    clip to ``tau_max_nm``, count the ticks clipped); a controller writes only the hook
    :meth:`_compute` and :meth:`reset`.

    Attributes
    ----------
    tau_max_nm : (float, float) or None
        Per-axis torque limit, N·m, applied by :meth:`update`; None = no limit.
    saturation_count : int
        Ticks in which at least one axis was clipped.
    """

    tau_max_nm: tuple[float, float] | None = None
    saturation_count: int = 0
    #: a disturbance observer (hil/controllers/eso.py DisturbanceObserver, not imported:
    #: eso builds on this module) whose estimate update() subtracts; None: off
    observer: Any = None
    #: the model feed-forward (N·m) the law's last torque holds (pid+level's friction): the
    #: observer estimates what is left beyond it, so the two do not cancel the same torque
    feedforward_nm: tuple[float, float] = (0.0, 0.0)

    @abc.abstractmethod
    def reset(self) -> None:
        """Forget all state (estimator, integrators, adaptive weights, counters)."""

    @abc.abstractmethod
    def _compute(self, t_s: float, meas: MeasurementLike) -> tuple[float, float]:
        """The control law of one tick: the torque demand before the limit."""

    def update(self, t_s: float, meas: MeasurementLike) -> tuple[float, float]:
        """One control tick at time ``t_s``; returns ``(tau_az_nm, tau_el_nm)``.

        Raises :class:`ControllerError` when the law's output is not finite.
        """
        obs = self.observer
        if obs is not None:  # before the law: adrc's PD reads the observer's state
            d1, d2 = obs.observe(t_s, meas)
        tau1, tau2 = self._compute(t_s, meas)
        if obs is not None:  # u − d̂, in the place Eq. 14 gives the network
            tau1, tau2 = tau1 - d1, tau2 - d2
        if not (math.isfinite(tau1) and math.isfinite(tau2)):
            raise ControllerError(f"non-finite torque ({tau1!r}, {tau2!r}) at t = {t_s:g} s")
        lim = self.tau_max_nm
        clipped = False
        if lim is not None:
            tau1, tau2, clipped = clip_pair(tau1, tau2, lim)
            if clipped:
                self.saturation_count += 1
        if obs is not None:
            ff1, ff2 = self.feedforward_nm
            obs.sent(tau1 - ff1, tau2 - ff2, clipped)
        return tau1, tau2


# --------------------------------------------------------------------------- references
class Reference(abc.ABC):
    """The commanded **inertial** gun angles as a function of time.

    Subclasses implement :meth:`reference`. Controllers call :meth:`sample`, the allocation-free
    form of the same thing (6 floats); the default :meth:`sample` goes through
    :meth:`reference`, and the concrete references below override it for speed.
    """

    @abc.abstractmethod
    def reference(self, t_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(qd, dqd, ddqd)``, each shape (2,): angle (rad), rate (rad/s), accel (rad/s²)."""

    def sample(self, t_s: float) -> tuple[float, float, float, float, float, float]:
        """``(qd_az, qd_el, dqd_az, dqd_el, ddqd_az, ddqd_el)`` as plain floats."""
        qd, dqd, ddqd = self.reference(t_s)
        return (
            float(qd[0]), float(qd[1]),
            float(dqd[0]), float(dqd[1]),
            float(ddqd[0]), float(ddqd[1]),
        )


class _DuckReference(Reference):
    """Adapts any object with a ``reference(t_s)`` method (not a :class:`Reference`)."""

    def __init__(self, inner: object) -> None:
        self._inner = inner

    def reference(self, t_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return self._inner.reference(t_s)  # type: ignore[attr-defined, no-any-return]


def as_reference(ref: object) -> Reference:
    """Return ``ref`` as a :class:`Reference` (wrapping a duck-typed one)."""
    if isinstance(ref, Reference):
        return ref
    if not callable(getattr(ref, "reference", None)):
        raise TypeError(f"reference must have a reference(t_s) method, got {type(ref).__name__}")
    return _DuckReference(ref)


@dataclass(frozen=True)
class StepReference(Reference):
    """Eq. 16: a step of both axes at ``t_step_s``; rate and acceleration commands are 0.

    Defaults are the paper's: 0 → 0.2 rad (azimuth) and 0 → 0.1 rad (elevation) at t = 2 s.
    Positional order is ``StepReference(t_step_s, step_az_rad, step_el_rad, ...)``.
    As in Eq. 16, ``dqd = ddqd = 0`` everywhere (the Dirac of a step is not commanded).
    """

    t_step_s: float = 2.0
    step_az_rad: float = 0.2
    step_el_rad: float = 0.1
    initial_az_rad: float = 0.0
    initial_el_rad: float = 0.0

    def __post_init__(self) -> None:
        for name in ("t_step_s", "step_az_rad", "step_el_rad", "initial_az_rad",
                     "initial_el_rad"):
            v = getattr(self, name)
            if not math.isfinite(v):
                raise ValueError(f"reference.{name} must be finite, got {v!r}")

    def sample(self, t_s: float) -> tuple[float, float, float, float, float, float]:
        if t_s >= self.t_step_s:
            return (self.initial_az_rad + self.step_az_rad,
                    self.initial_el_rad + self.step_el_rad, 0.0, 0.0, 0.0, 0.0)
        return (self.initial_az_rad, self.initial_el_rad, 0.0, 0.0, 0.0, 0.0)

    def reference(self, t_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        s = self.sample(t_s)
        return np.array(s[0:2]), np.array(s[2:4]), np.array(s[4:6])


@dataclass(frozen=True)
class HoldReference(Reference):
    """Hold a constant inertial angle (0 by default): the road / stabilisation test."""

    az_rad: float = 0.0
    el_rad: float = 0.0

    def sample(self, t_s: float) -> tuple[float, float, float, float, float, float]:
        return (self.az_rad, self.el_rad, 0.0, 0.0, 0.0, 0.0)

    def reference(self, t_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return np.array([self.az_rad, self.el_rad]), np.zeros(2), np.zeros(2)


# --------------------------------------------------------------------------- estimator
class InertialEstimator:
    """Inertial gun angles from encoder + gyro, the way a stabilizer in stabilised mode works.

    ``omega = omega_gyro − b̂`` (the drift calibration's bias ``gyro_bias_rad_s``, 0 by
    default) and ``theta_hat = q_enc(first update) + ∫ omega dt``, trapezoidal rule, with
    ``dt`` taken from successive ``t_s`` (never from a clock). With a static hull and ideal
    sensors this equals the encoder angle; with a moving hull it is the gun's inertial angle
    (plus the drift of any bias the calibration missed, as on the real thing).

    The bias is what a stabilizer's drift calibration measures at power-up with the vehicle
    at rest and the gun locked to the hull by the encoder loop (the gyro then reads its bias
    alone); the DSP keeps it in its model (hil.controllers.model.DspModel.gyro_bias_rad_s).
    Over a 10 s run a bias cannot be told from the hull's attitude with these sensors (an
    encoder on the relative angle, a gyro on the inertial rate), so it is not estimated
    on the move.

    Parameters
    ----------
    nominal_dt_s
        The loop period. Used only to count ticks whose actual ``dt`` differs from it by more
        than half a period (``dt_anomaly_count``): overruns and repeats are reported, not hidden.
    gyro_bias_rad_s
        ``(az, el)`` bias subtracted from the gyro rates, rad/s.

    Attributes
    ----------
    omega_az_rad_s, omega_el_rad_s : float
        The bias-corrected gyro rates of the last update (what the rate feedback uses).
    """

    __slots__ = ("nominal_dt_s", "theta_az_rad", "theta_el_rad", "dt_s", "dt_anomaly_count",
                 "omega_az_rad_s", "omega_el_rad_s", "_b_az", "_b_el",
                 "_t_prev_s", "_w_az_prev", "_w_el_prev", "_started")

    def __init__(self, nominal_dt_s: float | None = None,
                 gyro_bias_rad_s: tuple[float, float] = (0.0, 0.0)) -> None:
        if nominal_dt_s is not None and not (nominal_dt_s > 0 and math.isfinite(nominal_dt_s)):
            raise ValueError(f"dt_s must be > 0, got {nominal_dt_s!r}")
        self.nominal_dt_s = nominal_dt_s
        self._b_az, self._b_el = (float(gyro_bias_rad_s[0]), float(gyro_bias_rad_s[1]))
        self.reset()

    @property
    def gyro_bias_rad_s(self) -> tuple[float, float]:
        """The ``(az, el)`` bias subtracted from the gyro rates, rad/s."""
        return (self._b_az, self._b_el)

    def reset(self) -> None:
        self.theta_az_rad = 0.0
        self.theta_el_rad = 0.0
        self.omega_az_rad_s = 0.0
        self.omega_el_rad_s = 0.0
        self.dt_s = 0.0
        self.dt_anomaly_count = 0
        self._t_prev_s = 0.0
        self._w_az_prev = 0.0
        self._w_el_prev = 0.0
        self._started = False

    def update(self, t_s: float, q_az_rad: float, q_el_rad: float,
               omega_az_rad_s: float, omega_el_rad_s: float) -> float:
        """Advance to ``t_s``; returns the ``dt_s`` used (0 on the first update).

        Raises ``ValueError`` if time runs backwards.
        """
        w_az = omega_az_rad_s - self._b_az
        w_el = omega_el_rad_s - self._b_el
        if not self._started:
            self._started = True
            self.theta_az_rad = q_az_rad
            self.theta_el_rad = q_el_rad
            dt = 0.0
        else:
            dt = t_s - self._t_prev_s
            if dt < 0.0:
                raise ValueError(f"time ran backwards: t_s={t_s!r} after {self._t_prev_s!r}")
            half = 0.5 * dt
            # rebound, not +=: the same code runs on numpy arrays of N runs (the batched
            # controllers of hil.engine), where += would write into arrays others hold
            self.theta_az_rad = self.theta_az_rad + half * (self._w_az_prev + w_az)
            self.theta_el_rad = self.theta_el_rad + half * (self._w_el_prev + w_el)
            nom = self.nominal_dt_s
            if nom is not None and abs(dt - nom) > 0.5 * nom:
                self.dt_anomaly_count += 1
        self._t_prev_s = t_s
        self._w_az_prev = w_az
        self._w_el_prev = w_el
        self.omega_az_rad_s = w_az
        self.omega_el_rad_s = w_el
        self.dt_s = dt
        return dt


# --------------------------------------------------------------------------- nominal model
MassMatrixFn = Callable[[np.ndarray], np.ndarray]
GravityFn = Callable[[np.ndarray], np.ndarray]


@dataclass(frozen=True)
class NominalModel:
    """The controller's (nominal) model of the plant, injected: controllers never import plant.

    Parameters
    ----------
    mass_matrix
        ``q (2,) rad -> M(q) (2, 2) kg·m²``, evaluated at the **encoder** (relative) angles.
        The composition layer passes :meth:`DspModel.mass_matrix` (hil/controllers/model.py).
    gravity
        Optional ``q (2,) rad -> G(q) (2,) N·m`` for gravity feed-forward; ``None`` = no model.
    gyro_bias_rad_s
        ``(az, el)`` gyro biases of the drift calibration, rad/s, subtracted by the
        controllers' :class:`InertialEstimator`.
    friction
        Optional ``(axis, v_rad_s) -> F N·m``, the friction estimate on a relative rate
        (DspModel.friction_nm), for ``pid+level``'s feed-forward; ``None`` = no model.

    hil.run.factory builds it from the DSP's own model (hil.controllers.model.DspModel),
    never from the plant's parameters.
    """

    mass_matrix: MassMatrixFn
    gravity: GravityFn | None = None
    gyro_bias_rad_s: tuple[float, float] = (0.0, 0.0)
    friction: Callable[[int, float], float] | None = None

    def __post_init__(self) -> None:
        if not callable(self.mass_matrix):
            raise TypeError("model.mass_matrix must be callable")
        if self.gravity is not None and not callable(self.gravity):
            raise TypeError("model.gravity must be callable or None")


def clip_pair(v1: float, v2: float, lim: tuple[float, float]) -> tuple[float, float, bool]:
    """Clip each torque to +/- its limit; True when either was clipped."""
    l1, l2 = lim
    c1 = math.copysign(l1, v1) if (v1 > l1 or v1 < -l1) else v1
    c2 = math.copysign(l2, v2) if (v2 > l2 or v2 < -l2) else v2
    return c1, c2, (c1 != v1 or c2 != v2)


def mass_matrix_floats(fn: MassMatrixFn, q_az_rad: float, q_el_rad: float
                       ) -> tuple[float, float, float, float]:
    """``(M11, M12, M21, M22)`` as floats from a mass-matrix callable.

    A callable with a ``floats(q_az_rad, q_el_rad)`` method (hil.run.factory's model does)
    is asked for the floats directly: no array is built on the per-tick path.
    """
    fast = getattr(fn, "floats", None)
    if fast is not None:
        return fast(q_az_rad, q_el_rad)
    m = fn(np.array((q_az_rad, q_el_rad)))
    (m11, m12), (m21, m22) = m.tolist() if hasattr(m, "tolist") else m
    return float(m11), float(m12), float(m21), float(m22)


def gravity_floats(fn: GravityFn, q_az_rad: float, q_el_rad: float) -> tuple[float, float]:
    """``(G1, G2)`` N·m as floats from a gravity callable."""
    g = fn(np.array((q_az_rad, q_el_rad)))
    g1, g2 = g.tolist() if hasattr(g, "tolist") else g
    return float(g1), float(g2)
