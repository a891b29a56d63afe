"""The paper's SMC-RBF (Eq. 14) and plain SMC of hil/controllers/smc_rbf.py for N runs.

A vectorised copy of :class:`hil.controllers.SmcRbfController` (``_compute``, ``_adapt``,
``rbf_layer``; plain SMC is the same class with the network off, as in the scalar module):
every state is a (N,) array, the network's weights Ŵ are two (nodes, N) arrays (column 1
and column 2 of Ŵ for every run) and σ(x) a (nodes, N) array. The equations, their order
and the departures from the paper are the scalar module's (see its docstring); held equal to
it by tests/campaign/test_batched_controllers.py (1e-9 on the same measurement sequences).

It is built from a scalar controller (the one hil.run.factory builds): the gains and the
model are validated once, by the reference.
"""

from __future__ import annotations

import numpy as np

from hil.controllers import SmcRbfController, SmcRbfGains

from .batched_base import BatchController, BatchTorques, batch_switch
from .batched_model import BatchNominalMass

__all__ = ["BatchSmcRbf", "batch_rbf_layer"]


def batch_rbf_layer(x: tuple[np.ndarray, ...], centres: np.ndarray, b: float,
                    out: np.ndarray | None = None) -> np.ndarray:
    """:func:`hil.controllers.smc_rbf.rbf_layer` for N runs: σ, shape (nodes, N) (into
    ``out`` when given).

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


class BatchSmcRbf(BatchController):
    """SMC with RBF compensation (Eq. 14) for N runs, or plain SMC when ``use_rbf`` is False.

    Built from the scalar controller ``scalar`` (its gains, reference, network switch and
    nominal period), for ``n`` runs, with ``mass`` the batched twin of its nominal model.
    """

    def __init__(self, scalar: SmcRbfController, n: int, mass: BatchNominalMass) -> None:
        super().__init__(scalar, n)
        gains = scalar.gains
        self.use_rbf = scalar.use_rbf
        self._mass = mass.masses
        self._sw = gains.switching
        self._l1, self._l2 = gains.Lambda
        self._g1, self._g2 = gains.gamma
        self._n1, self._n2 = gains.nu
        self._p1, self._p2 = gains.phi
        self._r1 = gains.eps_N[0] + gains.tau_dN[0]
        self._r2 = gains.eps_N[1] + gains.tau_dN[1]
        self._robust = self._r1 > 0.0 or self._r2 > 0.0
        if isinstance(gains, SmcRbfGains):
            self._centres = np.array(gains.centres, dtype=float)[:, None]
            self._b = gains.b
            self._ig1, self._ig2 = 1.0 / gains.Gamma[0], 1.0 / gains.Gamma[1]
            self._wb = gains.weight_bound
            self._kappa = gains.kappa if gains.weight_bound != "none" else 0.0
            self._wmax = gains.w_norm_max
        else:
            self._centres = np.zeros((0, 1))
        self.reset()

    def _reset_law(self) -> None:
        self.estimator.reset()
        shape = (self._centres.shape[0], self.n)
        self._w1 = np.zeros(shape)  # column 1 of Ŵ (az output), one column per run
        self._w2 = np.zeros(shape)
        self._sig_prev: np.ndarray | None = None
        # σ of this tick and of the last one, alternately; and a product's scratch
        self._sig_buf = (np.empty(shape), np.empty(shape))
        self._tmp = np.empty(shape)
        z = np.zeros(self.n)
        self._s_prev = (z, z)
        self._s = (z, z)

    @property
    def W(self) -> np.ndarray:
        """Ŵ of every run, shape (N, nodes, 2) (a copy)."""
        return np.stack([self._w1.T, self._w2.T], axis=2)

    @property
    def s(self) -> tuple[np.ndarray, np.ndarray]:
        """Sliding variable of the last tick (Eq. 3), rad/s."""
        return self._s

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
            nrm = np.sqrt((w1 * w1).sum(axis=0) + (w2 * w2).sum(axis=0))
            over = nrm > wmax
            if over.any():
                f = np.where(over, wmax / np.where(over, nrm, 1.0), 1.0)
                w1 = np.where(over, w1 * f, w1)
                w2 = np.where(over, w2 * f, w2)
            self._w1, self._w2 = w1, w2

    def _compute(self, t_s: float, q_az_rad: np.ndarray, q_el_rad: np.ndarray,
                 omega_az_rad_s: np.ndarray, omega_el_rad_s: np.ndarray) -> BatchTorques:
        q1, q2, om1, om2 = q_az_rad, q_el_rad, omega_az_rad_s, omega_el_rad_s
        est = self.estimator
        dt = est.update(t_s, q1, q2, om1, om2)
        qd1, qd2, dqd1, dqd2, _, _ = self._sample(t_s)
        e1 = qd1 - est.theta_az_rad  # Eq. 2 on the inertial estimate
        e2 = qd2 - est.theta_el_rad
        s1 = (dqd1 - om1) + self._l1 * e1  # Eq. 3, rate feedback = gyro
        s2 = (dqd2 - om2) + self._l2 * e2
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
        if self.use_rbf:
            self._adapt(dt)
            buf = self._sig_buf[0] if self._sig_prev is not self._sig_buf[0] else \
                self._sig_buf[1]
            sig = batch_rbf_layer((e1, e2, q1, q2), self._centres, self._b, out=buf)
            tau1 = tau1 + np.einsum("jn,jn->n", self._w1, sig)  # P̂ = Ŵᵀσ(x), Eq. 9
            tau2 = tau2 + np.einsum("jn,jn->n", self._w2, sig)
            self._sig_prev = sig
            self._s_prev = (s1, s2)
        return tau1, tau2
