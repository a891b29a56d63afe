"""The redesigned SMC-RBF (hil/controllers/smc_rbf.py, ``smc_rbf``) for N runs.

A vectorised copy of :class:`hil.controllers.SmcRbfController` (``_rates``,
``_compensate``) and of its per-axis :class:`hil.controllers.smc_rbf.AxisNetwork`
(``learn``, ``output``, ``hold``) on :class:`.smc.BatchSlidingMode`: each axis'
weights are one (nodes + 1, N) array (row 0 the bias node), σ the same shape, and the
relative-rate filter, the projection and the anti-windup freeze (N,) arrays. The
equations, their order and the departures from the paper are the scalar module's (see its
docstring); held equal to it by tests/engine/test_controllers.py (1e-9 on the
same measurement sequences).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from hil.controllers import SmcRbfController
from hil.controllers.smc_rbf import AxisNetwork, scaled_rate

from .base import sum_rows
from .model import BatchNominalMass
from .smc import BatchSlidingMode

__all__ = ["BatchAxisNetwork", "BatchSmcRbfNet"]


class BatchAxisNetwork:
    """One axis' network (:class:`AxisNetwork`) for N runs, built from the scalar one."""

    def __init__(self, scalar: AxisNetwork, n: int) -> None:
        self.centres = np.array(scalar.centres, dtype=float)[:, None]  # (nodes, 1)
        self.k_exp = scalar.k_exp
        self.gain = scalar.gain
        self.p_max = scalar.p_max
        self.n = n
        self.reset()

    def reset(self) -> None:
        shape = (self.centres.shape[0] + 1, self.n)
        self.w = np.zeros(shape)  # w[0]: the bias node's weight
        self.sig = np.zeros(shape)
        self.sig[0] = 1.0
        self._tmp = np.empty(shape)
        self.p_raw = np.zeros(self.n)
        self.frozen = np.ones(self.n, dtype=bool)  # nothing to learn before the first tick
        self.s = np.zeros(self.n)
        self.norm2 = np.ones(self.n)
        self.updates = np.zeros(self.n, dtype=np.int64)
        self.frozen_ticks = np.zeros(self.n, dtype=np.int64)

    def learn(self, dt: float) -> None:
        """The update with the previous tick's σ and s, in the runs not frozen then."""
        if dt <= 0.0:
            return
        live = ~self.frozen
        if not live.any():
            return
        a = dt * self.gain * self.s / self.norm2
        a[self.frozen] = 0.0  # a frozen run's weights stay (clipping them again is a no-op)
        w = self.w
        w += a * self.sig
        np.clip(w, -self.p_max, self.p_max, out=w)  # projection onto the box
        self.updates += live

    def output(self, x: np.ndarray) -> np.ndarray:
        """σ(x) and the projected output P̂ (N·m) of every run; remembers σ.

        The exponential is numpy's, the scalar's ``math.exp``: equal to rounding, far
        inside the tests' 1e-9."""
        sig = self.sig
        sj = sig[1:]
        np.subtract(x, self.centres, out=sj)  # (nodes, N)
        np.multiply(sj, sj, out=sj)
        sj *= self.k_exp
        np.exp(sj, out=sj)
        tmp = self._tmp
        # sums row after row: the scalar's order, and the same in every column whatever the
        # batch size (sum_rows; einsum's is not: a case's result must not depend on its
        # chunk)
        p = sum_rows(np.multiply(self.w, sig, out=tmp))  # w[0]·1 + Σ w_j σ_j
        self.norm2 = sum_rows(np.multiply(sig, sig, out=tmp))  # 1 + Σ σ_j²
        self.p_raw = p
        return np.clip(p, -self.p_max, self.p_max)

    def hold(self, s: np.ndarray, torque_clipped: np.ndarray) -> None:
        """Whether each run's next update runs (anti-windup and output projection)."""
        p, lim = self.p_raw, self.p_max
        self.s = s
        self.frozen = torque_clipped | ((p >= lim) & (s > 0.0)) | ((p <= -lim) & (s < 0.0))
        self.frozen_ticks += self.frozen


class BatchSmcRbfNet(BatchSlidingMode):
    """SMC (Eq. 14) with the per-axis relative-rate network for N runs."""

    def __init__(self, scalar: SmcRbfController, n: int, mass: BatchNominalMass,
                 kernel: str = "auto") -> None:
        super().__init__(scalar, n, mass, kernel)
        self.use_network = scalar.use_network
        self.has_native_law = self.use_network  # the C law has the network, not its ablation
        self.networks = tuple(BatchAxisNetwork(net, n) for net in scalar.networks)
        self._tv = scalar.gains.rate_filter_s
        self._v0 = scalar.gains.rate_scale_rad_s
        self._tlim = scalar.gains.tau_max_nm or (math.inf, math.inf)
        self.reset()

    def _reset_network(self) -> None:
        for net in getattr(self, "networks", ()):
            net.reset()
        z = np.zeros(self.n)
        self.p_hat_nm = (z, z)
        self.rate_hat_rad_s = (z, z)
        self._q_prev: tuple[np.ndarray, np.ndarray] | None = None

    def native_numbers(self) -> dict[str, Any]:
        n1, n2 = self.networks
        return {**super().native_numbers(), "network": "smc_rbf", "networks": self.networks,
                "tv": self._tv, "v0": self._v0, "tlim1": self._tlim[0], "tlim2": self._tlim[1],
                "kexp1": n1.k_exp, "gain1": n1.gain, "pmax1": n1.p_max, "kexp2": n2.k_exp,
                "gain2": n2.gain, "pmax2": n2.p_max}

    def _native_done(self, p1: np.ndarray, p2: np.ndarray) -> None:
        assert self._native is not None
        self.p_hat_nm = (p1, p2)
        self.rate_hat_rad_s = self._native.rate_hat_rad_s

    def _rates(self, dt: float, q1: np.ndarray, q2: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray]:
        prev = self._q_prev
        self._q_prev = (q1, q2)
        if prev is None:
            z = np.zeros(self.n)
            return z, z
        v1, v2 = self.rate_hat_rad_s
        tv = self._tv
        den = tv + dt
        return (tv * v1 + (q1 - prev[0])) / den, (tv * v2 + (q2 - prev[1])) / den

    def _compensate(self, dt: float, e1: np.ndarray, e2: np.ndarray, q1: np.ndarray,
                    q2: np.ndarray, s1: np.ndarray, s2: np.ndarray, u1: np.ndarray,
                    u2: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
        v1, v2 = self._rates(dt, q1, q2)
        self.rate_hat_rad_s = (v1, v2)
        if not self.use_network:
            return None
        n1, n2 = self.networks
        n1.learn(dt)
        n2.learn(dt)
        p1 = n1.output(scaled_rate(v1, self._v0))  # the scalar's function (abs is numpy's)
        p2 = n2.output(scaled_rate(v2, self._v0))
        l1, l2 = self._tlim
        t1 = u1 + p1
        t2 = u2 + p2
        n1.hold(s1, (t1 > l1) | (t1 < -l1))  # anti-windup: update() will clip these
        n2.hold(s2, (t2 > l2) | (t2 < -l2))
        self.p_hat_nm = (p1, p2)
        return p1, p2
