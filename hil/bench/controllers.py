"""Per-tick cost of the controllers: ``python -m hil.bench.controllers``.

A benchmark, not a test (wall-clock figures vary by machine). It times ``update()`` of each
controller with the paper's mass matrix from ``plant.dynamics.mass_matrix`` (numpy), and
compares the float/``math`` RBF layer + weight update used in smc_rbf_paper.py with the same
arithmetic in numpy.
"""

from __future__ import annotations

import timeit
from typing import NamedTuple

import numpy as np

from hil.controllers import NAMES, PAPER_GAINS, NominalModel, StepReference, make_controller
from hil.controllers.smc_rbf_paper import rbf_layer
from plant import dynamics
from plant.params import PAPER


def _paper_mass_matrix(q: np.ndarray) -> np.ndarray:
    return dynamics.mass_matrix(q, PAPER)


class _Meas(NamedTuple):
    q_az_rad: float
    q_el_rad: float
    omega_az_rad_s: float
    omega_el_rad_s: float


def time_update_us(name: str, model: NominalModel, n: int = 20000) -> float:
    """Mean µs per ``update()`` over ``n`` ticks at 1 kHz (best of 5)."""
    gains = PAPER_GAINS.get(name, {"tau_max_nm": [49500.0, 41521.0]})  # smc_rbf: not printed
    ctrl = make_controller(name, gains, StepReference(t_step_s=0.0), model, 1e-3)
    meas = _Meas(0.01, 0.02, 0.001, -0.002)
    k = [0]

    def tick() -> None:
        k[0] += 1
        ctrl.update(k[0] * 1e-3, meas)

    return min(timeit.repeat(tick, number=n, repeat=5)) / n * 1e6


def _numpy_rbf_step(W: np.ndarray, x: np.ndarray, c: np.ndarray, b: float, s: np.ndarray,
                    inv_gamma: np.ndarray, dt: float) -> np.ndarray:
    sig = np.exp(-np.sum((x[None, :] - c[:, None]) ** 2, axis=1) / (2 * b * b))
    p = W.T @ sig
    W += dt * np.outer(sig, s) * inv_gamma
    return p


def _float_rbf_step(w1: list[float], w2: list[float], x: tuple[float, ...],
                    c: tuple[float, ...], b: float, s1: float, s2: float, ig1: float,
                    ig2: float, dt: float) -> tuple[float, float]:
    sig = rbf_layer(x, c, b)
    p1 = p2 = 0.0
    a1, a2 = dt * s1 * ig1, dt * s2 * ig2
    for j, sj in enumerate(sig):
        p1 += w1[j] * sj
        p2 += w2[j] * sj
        w1[j] += a1 * sj
        w2[j] += a2 * sj
    return p1, p2


def compare_rbf_us(n: int = 50000) -> tuple[float, float]:
    """(float µs, numpy µs) for one 7×4 Gaussian layer + Ŵᵀσ + 7×2 Euler update."""
    c = PAPER_GAINS["smc_rbf_paper"].centres  # type: ignore[union-attr]
    w1, w2 = [0.0] * 7, [0.0] * 7
    x = (0.01, 0.02, 0.1, 0.05)
    t_f = min(timeit.repeat(lambda: _float_rbf_step(w1, w2, x, c, 8.0, 0.3, -0.2, 0.01,
                                                    0.01, 1e-3), number=n, repeat=5))
    W = np.zeros((7, 2))
    xa, ca, sa, ig = np.array(x), np.array(c), np.array([0.3, -0.2]), np.array([0.01, 0.01])
    t_n = min(timeit.repeat(lambda: _numpy_rbf_step(W, xa, ca, 8.0, sa, ig, 1e-3),
                            number=n, repeat=5))
    return t_f / n * 1e6, t_n / n * 1e6


def main() -> None:
    paper = NominalModel(_paper_mass_matrix)
    m0 = _paper_mass_matrix(np.zeros(2))
    const = NominalModel(lambda q: m0)
    for name in NAMES:
        print(f"{name:13s} update: {time_update_us(name, paper):6.2f} µs (paper M(q) in numpy), "
              f"{time_update_us(name, const):6.2f} µs (constant M)")
    f, n = compare_rbf_us()
    print(f"RBF layer + update: floats {f:.2f} µs, numpy {n:.2f} µs")


if __name__ == "__main__":
    main()
