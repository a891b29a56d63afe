"""The sliding-mode part of hil/controllers/smc.py for N runs, and plain SMC.

A vectorised copy of :class:`hil.controllers.smc.SlidingModeController` (``_compute``):
every state is a (N,) array; the equations, their order and the departures from the paper
are the scalar module's (see its docstring). :class:`BatchSlidingMode` computes Eq. 14's u
and asks the hook :meth:`BatchSlidingMode._compensate` for the network's P̂, as the scalar
class does; :class:`BatchPlainSmc` is the hook returning nothing (the ablation), and the
networks are hil/engine/controllers/smc_rbf_paper.py and smc_rbf.py. Held equal
to the scalar controllers by tests/engine/test_controllers.py (1e-9 on the same
measurement sequences).

It is built from a scalar controller (the one hil.run.factory builds): the gains and the
model are validated once, by the reference.

With ``kernel`` "c" (or "auto" where a C compiler builds it) the law after the estimator
runs in C, :class:`.native.NativeSmcLaw` (the same equations, held to the scalar
controllers by the same tests): plain SMC, smc_rbf with its network, smc_rbf_paper.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from hil.controllers.smc import SlidingModeController

from . import native
from .base import BatchController, BatchTorques, batch_switch
from .model import BatchNominalMass

__all__ = ["BatchPlainSmc", "BatchSlidingMode"]


class BatchSlidingMode(BatchController):
    """Eq. 14's sliding-mode torque u for N runs, plus the P̂ of :meth:`_compensate`.

    Built from the scalar controller ``scalar`` (its gains, reference, nominal period and
    gyro biases), for ``n`` runs, with ``mass`` the batched twin of its nominal model;
    ``kernel`` "numpy", "c" or "auto" (the C law where this law has one and it builds).
    """

    #: whether native.NativeSmcLaw has this law (the subclass says)
    has_native_law = False

    def __init__(self, scalar: SlidingModeController, n: int, mass: BatchNominalMass,
                 kernel: str = "auto") -> None:
        super().__init__(scalar, n)
        if kernel not in ("numpy", "c", "auto"):
            raise ValueError(f"kernel must be 'numpy', 'c' or 'auto', got {kernel!r}")
        self._kernel = kernel
        self._native: native.NativeSmcLaw | None = None
        gains = scalar.gains
        self.mass_model = mass
        self._mass = mass.masses
        self._sw = gains.switching
        self._l1, self._l2 = gains.Lambda
        self._g1, self._g2 = gains.gamma
        self._n1, self._n2 = gains.nu
        self._p1, self._p2 = gains.phi
        self._r1, self._r2 = gains.beta_nm
        self._robust = self._r1 > 0.0 or self._r2 > 0.0

    def _reset_law(self) -> None:
        self.estimator.reset()
        z = np.zeros(self.n)
        self._s = (z, z)
        self._reset_network()
        if self._native is not None:
            self._native.reset()
        elif self.has_native_law and (self._kernel == "c" or (
                self._kernel == "auto" and native.available())):
            self._native = native.NativeSmcLaw(self)

    @property
    def kernel(self) -> str:
        """"c" when the law runs in C, else "numpy"."""
        return "numpy" if self._native is None else "c"

    def _reset_network(self) -> None:
        """Forget the network's state; none in plain SMC."""

    @property
    def s(self) -> tuple[np.ndarray, np.ndarray]:
        """Sliding variable of the last tick (Eq. 3), rad/s."""
        return self._s

    def native_numbers(self) -> dict[str, Any]:
        """What the C law (:class:`.native.NativeSmcLaw`) takes of this twin: the
        law's kind (``network``), its switching function and its numbers by name."""
        m = self.mass_model.model
        return {"network": "none", "switching": self._sw, "robust": self._robust,
                "l1": self._l1, "l2": self._l2, "g1": self._g1, "g2": self._g2,
                "n1": self._n1, "n2": self._n2, "p1": self._p1, "p2": self._p2,
                "r1": self._r1, "r2": self._r2, "m11_0": m.m11_0_kg_m2, "b": m.m11_cos_kg_m2,
                "c": m.m11_cos2_kg_m2, "rotor_az": m.rotor_az_kg_m2,
                "m22": m.m22_kg_m2 + m.rotor_el_kg_m2}  # as BatchNominalMass

    def _native_done(self, p1: np.ndarray, p2: np.ndarray) -> None:
        """After a tick of the C law: what the subclass keeps of it (P̂ of every run)."""

    def _compensate(self, dt: float, e1: np.ndarray, e2: np.ndarray, q1: np.ndarray,
                    q2: np.ndarray, s1: np.ndarray, s2: np.ndarray, u1: np.ndarray,
                    u2: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
        """The network's P̂ (N·m) for every run, or None for none (plain SMC)."""
        return None

    def _compute(self, t_s: float, q_az_rad: np.ndarray, q_el_rad: np.ndarray,
                 omega_az_rad_s: np.ndarray, omega_el_rad_s: np.ndarray) -> BatchTorques:
        q1, q2 = q_az_rad, q_el_rad
        est = self.estimator
        dt = est.update(t_s, q1, q2, omega_az_rad_s, omega_el_rad_s)
        qd1, qd2, dqd1, dqd2, _, _ = self._sample(t_s)
        if self._native is not None:
            s1, s2, p1, p2, tau1, tau2 = self._native.compute(dt, (qd1, qd2, dqd1, dqd2), q1,
                                                              q2, est)
            self._s = (s1, s2)
            self._native_done(p1, p2)
            return tau1, tau2
        e1 = qd1 - est.theta_az_rad  # Eq. 2 on the inertial estimate
        e2 = qd2 - est.theta_el_rad
        s1 = (dqd1 - est.omega_az_rad_s) + self._l1 * e1  # Eq. 3, rate feedback = gyro − b̂
        s2 = (dqd2 - est.omega_el_rad_s) + self._l2 * e2
        self._s = (s1, s2)
        sw1 = batch_switch(self._sw, s1, self._p1)
        sw2 = batch_switch(self._sw, s2, self._p2)
        m11, m12, m21, m22 = self._mass(q1, q2)
        a1 = self._n1 * sw1 + self._g1 * s1  # Eq. 14: ν sw(s) + γ s ("γ = 10" read as ν)
        a2 = self._n2 * sw2 + self._g2 * s2
        tau1 = m11 * a1 if m12 is None else m11 * a1 + m12 * a2
        tau2 = m22 * a2 if m21 is None else m21 * a1 + m22 * a2
        if self._robust:
            # Eq. 13's β with the sign that reduces |s| (as the scalar law)
            tau1 = tau1 + self._r1 * sw1
            tau2 = tau2 + self._r2 * sw2
        p = self._compensate(dt, e1, e2, q1, q2, s1, s2, tau1, tau2)
        if p is None:
            return tau1, tau2
        return tau1 + p[0], tau2 + p[1]


class BatchPlainSmc(BatchSlidingMode):
    """Plain SMC for N runs: Eq. 14 without the network (P̂ ≡ 0)."""

    has_native_law = True

    def __init__(self, scalar: SlidingModeController, n: int, mass: BatchNominalMass,
                 kernel: str = "auto") -> None:
        super().__init__(scalar, n, mass, kernel)
        self.reset()
