"""The DSP's nominal model on arrays: M(q) of N runs at once.

:class:`BatchNominalMass` is the vectorised copy of
:meth:`hil.controllers.model.DspModel.mass_floats` (Eq. 1's M11 and M22 plus the reflected
rotor inertias; M12 = M21 = 0), held equal to it by
tests/engine/test_controllers.py. It reads the same :class:`DspModel` the scalar
controllers get from hil.run.factory.nominal_model (the preset's ``model:``, never its plant:
a case's mismatch changes the plant and leaves this model alone).
"""

from __future__ import annotations

import numpy as np

from hil.controllers.model import DspModel

__all__ = ["BatchNominalMass"]


class BatchNominalMass:
    """``masses(q_az_rad, q_el_rad) -> (M11, None, None, M22)`` on (N,) arrays, kg·m².

    M12 and M21 are None: structurally zero in Eq. 1 (the batched SMC skips their terms).
    """

    def __init__(self, model: DspModel) -> None:
        self.model = model
        self._m11_0 = model.m11_0_kg_m2
        self._rotor_az = model.rotor_az_kg_m2
        self._b = model.m11_cos_kg_m2
        self._c = model.m11_cos2_kg_m2
        self._m22 = model.m22_kg_m2 + model.rotor_el_kg_m2

    def masses(self, q_az_rad: np.ndarray, q_el_rad: np.ndarray
               ) -> tuple[np.ndarray, None, None, float]:
        c2 = np.cos(q_el_rad)
        m11 = self._m11_0 + self._b * c2 + self._c * c2 * c2  # as DspModel.mass_floats
        return m11 + self._rotor_az, None, None, self._m22
