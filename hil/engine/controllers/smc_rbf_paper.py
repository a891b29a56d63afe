"""The paper's SMC-RBF (hil/controllers/smc_rbf_paper.py) for N runs.

A vectorised copy of :class:`hil.controllers.PaperSmcRbfController` (``_compensate``,
``_adapt``, ``rbf_layer``) on :class:`.smc.BatchSlidingMode`: the network's
weights Ŵ are two (nodes, N) arrays (column 1 and column 2 of Ŵ for every run) and σ(x) a
(nodes, N) array. The equations, their order and the departures from the paper are the
scalar module's (see its docstring); held equal to it by
tests/engine/test_controllers.py (1e-9 on the same measurement sequences).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from hil.controllers import PaperSmcRbfController

from .base import sum_rows
from .model import BatchNominalMass
from .smc import BatchSlidingMode

__all__ = ["BatchPaperSmcRbf", "batch_rbf_layer"]


def batch_rbf_layer(x: tuple[np.ndarray, ...], centres: np.ndarray, b: float,
                    out: np.ndarray | None = None) -> np.ndarray:
    """:func:`hil.controllers.smc_rbf_paper.rbf_layer` for N runs: σ, shape (nodes, N)
    (into ``out`` when given).

    ``centres`` has shape (nodes, 1). The squared distance to the centre c·[1, …, 1] is
    expanded, ‖x − c·1‖² = Σxᵢ² − 2c·Σxᵢ + m·c² (m inputs), so the (nodes, N) work is two
    operations and the exponential instead of three per input; the scalar sums (xᵢ − c)²
    input by input. The two differ by rounding of the sum (≤ 1e-15 of ‖x‖² + m·c², far
    inside the 1e-9 the tests hold them to).
    """
    k = -0.5 / (b * b)  # paper prints exp(+…): typo, the Gaussian must decay
    sx = x[0] + x[1]
    sxx = x[0] * x[0]
    sxx += x[1] * x[1]
    for xi in x[2:]:
        sx += xi
        sxx += xi * xi
    sxx *= k
    d2 = np.multiply(-2.0 * k * centres, sx, out=out)  # k·‖x − c·1‖², (nodes, N)
    d2 += sxx
    d2 += (len(x) * k) * (centres * centres)
    return np.exp(d2, out=d2)


class BatchPaperSmcRbf(BatchSlidingMode):
    """SMC with the paper's RBF compensation (Eq. 14) for N runs."""

    has_native_law = True  # hil/engine/c/batch_smc.c's use_net 2

    def __init__(self, scalar: PaperSmcRbfController, n: int, mass: BatchNominalMass,
                 kernel: str = "auto") -> None:
        super().__init__(scalar, n, mass, kernel)
        gains = scalar.gains
        self._centres = np.array(gains.centres, dtype=float)[:, None]
        self._b = gains.b
        self._ig1, self._ig2 = 1.0 / gains.Gamma[0], 1.0 / gains.Gamma[1]
        self._wb = gains.weight_bound
        self._kappa = gains.kappa if gains.weight_bound != "none" else 0.0
        self._wmax = gains.w_norm_max
        self.reset()

    def _reset_network(self) -> None:
        shape = (self._centres.shape[0], self.n)
        self._w1 = np.zeros(shape)  # column 1 of Ŵ (az output), one column per run
        self._w2 = np.zeros(shape)
        self._sig_prev: np.ndarray | None = None
        # σ of this tick and of the last one, alternately; and a product's scratch
        self._sig_buf = (np.empty(shape), np.empty(shape))
        self._tmp = np.empty(shape)
        z = np.zeros(self.n)
        self._s_prev = (z, z)

    def native_numbers(self) -> dict[str, Any]:
        return {**super().native_numbers(), "network": "paper",
                "centres": self._centres[:, 0], "width": self._b, "ig1": self._ig1,
                "ig2": self._ig2, "kappa": self._kappa, "e_mod": self._wb == "e",
                "wmax": self._wmax}

    def weight_columns(self) -> tuple[np.ndarray, np.ndarray]:
        """Ŵ's two columns (nodes, N) as this twin holds them (the C law updates them)."""
        return self._w1, self._w2

    @property
    def W(self) -> np.ndarray:
        """Ŵ of every run, shape (N, nodes, 2) (a copy)."""
        return np.stack([self._w1.T, self._w2.T], axis=2)

    def _adapt(self, dt: float) -> None:
        """Explicit Euler step of Eq. 10 (+ leakage) with the previous tick's σ, s and Ŵ."""
        sig = self._sig_prev
        if sig is None or dt == 0.0:
            return
        s1, s2 = self._s_prev
        a1 = dt * s1 * self._ig1  # σ sᵀ Γ⁻¹: Γ on the right, the only form that type-checks
        a2 = dt * s2 * self._ig2
        w1, w2 = self._w1, self._w2  # updated in place (nothing else holds them)
        if self._kappa:
            # σ-mod: −κŴ; e-mod: −κ‖s‖Ŵ (as the scalar law)
            k = self._kappa if self._wb == "sigma" else self._kappa * np.hypot(s1, s2)
            f = 1.0 - dt * k
            w1 *= f
            w2 *= f
        w1 += np.multiply(sig, a1, out=self._tmp)
        w2 += np.multiply(sig, a2, out=self._tmp)
        wmax = self._wmax
        if wmax is not None:
            nrm = np.sqrt(sum_rows(w1 * w1) + sum_rows(w2 * w2))
            over = nrm > wmax
            if over.any():
                f = np.where(over, wmax / np.where(over, nrm, 1.0), 1.0)
                w1 = np.where(over, w1 * f, w1)
                w2 = np.where(over, w2 * f, w2)
            self._w1, self._w2 = w1, w2

    def _compensate(self, dt: float, e1: np.ndarray, e2: np.ndarray, q1: np.ndarray,
                    q2: np.ndarray, s1: np.ndarray, s2: np.ndarray, u1: np.ndarray,
                    u2: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        self._adapt(dt)
        buf = self._sig_buf[0] if self._sig_prev is not self._sig_buf[0] else self._sig_buf[1]
        sig = batch_rbf_layer((e1, e2, q1, q2), self._centres, self._b, out=buf)
        # P̂ = Ŵᵀσ(x), Eq. 9: sums row after row, the same in every column whatever the
        # batch size (sum_rows: a case's result must not depend on it)
        p1 = sum_rows(np.multiply(self._w1, sig, out=self._tmp))
        p2 = sum_rows(np.multiply(self._w2, sig, out=self._tmp))
        self._sig_prev = sig
        self._s_prev = (s1, s2)
        return p1, p2
