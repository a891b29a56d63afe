"""Sliding-mode control with the paper's RBF network (Eqs. 9, 10, 14, 15), as printed.

Kept for the reproduction (``smc_rbf_paper``): the redesigned network that can compensate
what the plant does is hil/controllers/smc_rbf.py. The sliding-mode part is
hil/controllers/smc.py; this module adds the network::

    τ          = u + Ŵᵀ σ(x)                                              Eq. 14
    σ_j(x)     = exp(−‖x − c_j‖² / (2 b²)),  x = [e1, e2, q1, q2]         Eq. 15, sign fixed
    dŴ/dt      = σ(x) sᵀ Γ⁻¹  [− κ Ŵ  |  − κ ‖s‖ Ŵ]                        Eq. 10, Γ on the right

Departures from the paper, each also marked at its line:

* Eq. 15 prints ``exp(+‖x−c‖²/(2b²))``: a typo (it grows without bound); we use ``exp(−…)``.
* Eq. 10 prints Ŵ̇ = Γ⁻¹ σ sᵀ with Ŵ 7×2 and Γ 2×2: it only type-checks as σ sᵀ Γ⁻¹.
* Centres "c = [−3 … 3]" with 4 inputs: read as 7 nodes, node j centred at c_j on *every*
  input, i.e. c_j = j·[1, 1, 1, 1], j = −3 … 3.
* Ŵ is integrated by explicit Euler with the estimator's dt: Ŵ(t_k) = Ŵ(t_{k−1}) +
  dt_k·Ŵ̇(t_{k−1}), so τ_k uses weights that do not yet depend on the tick-k measurement.
* σ-/e-modification and a norm clip of Ŵ are options (off in the paper-literal preset).
"""

from __future__ import annotations

import math

import numpy as np

from .base import NominalModel, Reference
from .gains import PaperSmcRbfGains
from .smc import SlidingModeController

__all__ = ["PaperSmcRbfController", "rbf_layer"]


def rbf_layer(x: tuple[float, ...], centres: tuple[float, ...], b: float) -> list[float]:
    """Eq. 15 with the sign fixed: σ_j = exp(−‖x − c_j·1‖² / (2b²)) for each centre c_j."""
    k = -0.5 / (b * b)  # paper prints exp(+…): typo, the Gaussian must decay
    out = []
    for c in centres:
        d2 = 0.0
        for xi in x:
            d = xi - c
            d2 += d * d
        out.append(math.exp(k * d2))
    return out


class PaperSmcRbfController(SlidingModeController):
    """SMC with the paper's RBF compensation (Eq. 14).

    Parameters: as :class:`hil.controllers.smc.SlidingModeController`, with
    :class:`PaperSmcRbfGains`.
    """

    def __init__(self, gains: PaperSmcRbfGains, reference: Reference | object,
                 model: NominalModel, dt_s: float | None = None) -> None:
        if not isinstance(gains, PaperSmcRbfGains):
            raise TypeError(f"the paper's SMC-RBF needs PaperSmcRbfGains (Gamma, centres, b, "
                            f"...), got {type(gains).__name__}")
        self._centres = gains.centres
        self._b = gains.b
        self._ig1, self._ig2 = 1.0 / gains.Gamma[0], 1.0 / gains.Gamma[1]
        self._wb = gains.weight_bound
        self._kappa = gains.kappa if gains.weight_bound != "none" else 0.0
        self._wmax = gains.w_norm_max
        super().__init__(gains, reference, model, dt_s)
        self.reset()

    def _reset_network(self) -> None:
        n = len(self._centres)
        self._w1 = [0.0] * n  # column 1 of Ŵ (az output)
        self._w2 = [0.0] * n  # column 2 of Ŵ (el output)
        self._sig_prev: list[float] | None = None
        self._s_prev = (0.0, 0.0)
        self._sig: list[float] = [0.0] * n

    @property
    def W(self) -> np.ndarray:
        """Current weight estimate Ŵ, shape (n_nodes, 2) (a copy)."""
        return np.array([self._w1, self._w2]).T.reshape(len(self._centres), 2)

    @W.setter
    def W(self, value: np.ndarray) -> None:
        w = np.asarray(value, dtype=float)
        if w.shape != (len(self._centres), 2):
            raise ValueError(f"W must have shape ({len(self._centres)}, 2), got {w.shape}")
        self._w1 = w[:, 0].tolist()
        self._w2 = w[:, 1].tolist()

    @property
    def sigma(self) -> list[float]:
        """Hidden-layer output σ(x) of the last tick."""
        return list(self._sig)

    def _adapt(self, dt: float) -> None:
        """Explicit Euler step of Eq. 10 (+ leakage) with the previous tick's σ, s and Ŵ."""
        sig = self._sig_prev
        if sig is None or dt == 0.0:
            return
        s1, s2 = self._s_prev
        a1 = dt * s1 * self._ig1  # σ sᵀ Γ⁻¹: Γ on the right, the only form that type-checks
        a2 = dt * s2 * self._ig2
        w1, w2 = self._w1, self._w2
        if self._kappa:
            # σ-mod: −κŴ; e-mod: −κ‖s‖Ŵ (Ioannou / Narendra–Annaswamy, leakage not Γ-weighted)
            k = self._kappa if self._wb == "sigma" else self._kappa * math.hypot(s1, s2)
            f = 1.0 - dt * k
            for j, sj in enumerate(sig):
                w1[j] = f * w1[j] + a1 * sj
                w2[j] = f * w2[j] + a2 * sj
        else:
            for j, sj in enumerate(sig):
                w1[j] += a1 * sj
                w2[j] += a2 * sj
        wmax = self._wmax
        if wmax is not None:
            nrm = math.sqrt(sum(v * v for v in w1) + sum(v * v for v in w2))
            if nrm > wmax:
                f = wmax / nrm
                self._w1 = [v * f for v in w1]
                self._w2 = [v * f for v in w2]

    def _compensate(self, dt: float, e1: float, e2: float, q1: float, q2: float,
                    s1: float, s2: float, u1: float, u2: float) -> tuple[float, float]:
        self._adapt(dt)
        sig = rbf_layer((e1, e2, q1, q2), self._centres, self._b)
        p1 = 0.0
        p2 = 0.0
        for w1j, w2j, sj in zip(self._w1, self._w2, sig, strict=True):
            p1 += w1j * sj  # P̂ = Ŵᵀσ(x), Eq. 9
            p2 += w2j * sj
        self._sig = sig
        self._sig_prev = sig
        self._s_prev = (s1, s2)
        return p1, p2
