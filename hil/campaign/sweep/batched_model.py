"""The controllers' nominal model on arrays: M(q) of N runs at once.

:class:`BatchNominalMass` is the vectorised copy of :meth:`hil.run.factory.NominalMass.floats`
(Eq. 1's M11 and M22 plus the reflected rotor inertias; M12 = M21 = 0), held equal to it by
tests/campaign/test_batched_controllers.py. It is built from the same plant parameters
(today's controllers take their model from the preset's plant, hil.run.factory.nominal_model;
when the DSP-model issue gives the controllers their own nominal model, this copy follows it).
"""

from __future__ import annotations

import numpy as np

from hil.run.factory import NominalMass, nominal_model
from plant import dynamics
from plant.params import PlantParams

__all__ = ["BatchNominalMass", "batch_nominal_model"]


class BatchNominalMass:
    """``masses(q_az_rad, q_el_rad) -> (M11, M12, M21, M22)`` on (N,) arrays, kg·m².

    M12 and M21 are None: structurally zero in Eq. 1 (the batched SMC skips their terms).
    """

    def __init__(self, params: PlantParams) -> None:
        scalar = NominalMass(params)
        k = dynamics.coefficients(params)
        self.scalar = scalar
        self.jr_az = scalar.jr_az
        self.jr_el = scalar.jr_el
        self._m11_0, self._b, self._c = k.m11_0, k.b, k.c
        self._m22 = self._c + self.jr_el

    def masses(self, q_az_rad: np.ndarray, q_el_rad: np.ndarray
               ) -> tuple[np.ndarray, None, None, float]:
        c2 = np.cos(q_el_rad)
        m11 = self._m11_0 + self._b * c2 + self._c * c2 * c2  # Eq. 1 M11, as NominalMass.floats
        return m11 + self.jr_az, None, None, self._m22


def batch_nominal_model(params: PlantParams) -> BatchNominalMass:
    """The batched twin of :func:`hil.run.factory.nominal_model` (no gravity model today)."""
    _, gravity = nominal_model(params)
    if gravity is not None:  # pragma: no cover - wire the batched gravity when it exists
        raise NotImplementedError("the nominal model has a gravity term: batch it too")
    return BatchNominalMass(params)
