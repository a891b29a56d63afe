"""What every batched controller shares: N runs of one controller law on numpy arrays.

A batched controller is the vectorised copy of one scalar controller of hil.controllers:
the same equations in the same order, with every state a (N,) array (one entry per run) or
a (nodes, N) array for a network. The scalar controllers stay the reference;
tests/engine/test_controllers.py feeds both the same measurement sequences and
holds their torques equal within 1e-9.

:class:`BatchController` is :class:`hil.controllers.Controller` for N runs: :meth:`update`
is concrete and does what the scalar ``update`` does to the output of the hook
:meth:`_compute` (refuse a non-finite torque, clip to ``tau_max_nm``, count the clipped
ticks), per run. Where the scalar controller raises ``ControllerError`` for a non-finite
torque, one run of a batch cannot stop the others: that run is marked ``failed`` and
commands zero torque from then on (the safe state of the plant side), for good.

The gains and the reference are one for the whole batch (the runs of a batch differ in
their plant and excitation, not in their controller); the reference is sampled once per
tick as plain floats. The inertial estimate is :class:`hil.controllers.InertialEstimator`
itself, with the scalar's gyro biases, fed (N,) arrays (its trapezoid and its bias
subtraction run unchanged on them; dt is one float per tick).
"""

from __future__ import annotations

import abc

import numpy as np

from hil.controllers import Controller, InertialEstimator, Reference

__all__ = ["BatchController", "BatchTorques", "batch_switch", "sum_rows"]

BatchTorques = tuple[np.ndarray, np.ndarray]


def sum_rows(x: np.ndarray) -> np.ndarray:
    """Σ over axis 0 of a (rows, N) block, row after row, in every column alike.

    numpy's ``x.sum(axis=0)`` adds row after row when N > 1, but for one column (a
    contiguous run of rows) it sums pairwise from 8 rows on, which rounds differently: a
    batch of one would then not give a case the numbers it gets in any larger batch."""
    if x.shape[1] != 1:
        return x.sum(axis=0)
    out = x[0].copy()
    for row in x[1:]:
        out += row
    return out


def batch_switch(kind: str, s: np.ndarray, phi: float) -> np.ndarray:
    """:func:`hil.controllers.smc_rbf.switch` on arrays: sgn, sat(s/φ) or tanh(s/φ)."""
    if kind == "sgn":
        return np.sign(s)
    if kind == "sat":
        return np.minimum(np.maximum(s / phi, -1.0), 1.0)
    if kind == "tanh":
        return np.tanh(s / phi)
    raise ValueError(f"unknown switching function {kind!r}")


class BatchController(abc.ABC):
    """N runs of one controller: arrays of measurements in, arrays of torques out.

    Attributes
    ----------
    n : int
        Runs in the batch.
    tau_max_nm : (float, float) or None
        Per-axis torque limit, N·m, applied by :meth:`update` (the scalar controller's).
    saturation_count : (N,) int array
        Ticks in which at least one axis of the run was clipped.
    failed : (N,) bool array
        Runs whose law produced a non-finite torque (zero torque from then on).
    """

    #: the scalar controller this one copies (the reference of the equality tests)
    scalar: Controller

    def __init__(self, scalar: Controller, n: int) -> None:
        if n < 1:
            raise ValueError(f"a batch needs n >= 1 runs, got {n!r}")
        self.gains = scalar.gains  # type: ignore[attr-defined]
        if self.gains.gravity_ff:  # pragma: no cover - the nominal model has no gravity today
            raise NotImplementedError("batched gravity feed-forward")
        est = scalar.estimator  # type: ignore[attr-defined]
        self.estimator = InertialEstimator(est.nominal_dt_s, est.gyro_bias_rad_s)
        self.scalar = scalar
        self.n = n
        self.tau_max_nm = scalar.tau_max_nm
        self.reference: Reference = scalar.reference  # type: ignore[attr-defined]
        self._sample = self.reference.sample

    def reset(self) -> None:
        """Forget all state (estimator, integrators, weights, counters, failures)."""
        self.saturation_count = np.zeros(self.n, dtype=np.int64)
        self.failed = np.zeros(self.n, dtype=bool)
        self._any_failed = False
        self._reset_law()

    @abc.abstractmethod
    def _reset_law(self) -> None:
        """Forget the law's own state."""

    @abc.abstractmethod
    def _compute(self, t_s: float, q_az_rad: np.ndarray, q_el_rad: np.ndarray,
                 omega_az_rad_s: np.ndarray, omega_el_rad_s: np.ndarray) -> BatchTorques:
        """The control law of one tick for every run: the torque demands before the limit."""

    def update(self, t_s: float, q_az_rad: np.ndarray, q_el_rad: np.ndarray,
               omega_az_rad_s: np.ndarray, omega_el_rad_s: np.ndarray) -> BatchTorques:
        """One control tick of every run at ``t_s``; returns ``(tau_az_nm, tau_el_nm)``.

        Encoder angles relative (rad), gyro rates inertial (rad/s), as the scalar
        ``Controller.update`` takes them from a measurement. (A failed run computes NaN:
        the caller silences numpy's warnings for the loop, ``numpy.errstate``, once.)
        """
        tau1, tau2 = self._compute(t_s, q_az_rad, q_el_rad, omega_az_rad_s, omega_el_rad_s)
        if not (np.isfinite(tau1).all() and np.isfinite(tau2).all()):
            self.failed |= ~(np.isfinite(tau1) & np.isfinite(tau2))
            self._any_failed = True
        if self._any_failed:
            tau1 = np.where(self.failed, 0.0, tau1)
            tau2 = np.where(self.failed, 0.0, tau2)
        lim = self.tau_max_nm
        if lim is not None:
            c1 = np.minimum(np.maximum(tau1, -lim[0]), lim[0])
            c2 = np.minimum(np.maximum(tau2, -lim[1]), lim[1])
            self.saturation_count += (c1 != tau1) | (c2 != tau2)
            tau1, tau2 = c1, c2
        return tau1, tau2
