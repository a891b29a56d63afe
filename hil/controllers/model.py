"""The DSP's own model of the plant: the numbers written into its firmware.

A real stabilizer DSP carries a nominal model of the platform it was designed for; the
bench (and the tank) differ from it. :class:`DspModel` is that model, as plain numbers:
the controllers read it and nothing else (never the plant's parameters). hil.config builds
it from a preset's ``model:`` section, by default from the preset's nominal plant
(hil/config/model.py); ``--mismatch`` changes the plant and leaves this model alone.

What the controllers use (SI units; axis 1 az, axis 2 el):

* the inertia each motor accelerates, Eq. 1's M(q) plus the reflected rotor inertia:
  ``M11(q2) = m11_0 + m11_cos·cos q2 + m11_cos2·cos² q2 + rotor_az``,
  ``M22 = m22 + rotor_el``, ``M12 = M21 = 0`` (Eq. 1);
* the static gravity moment the equilibrator leaves: ``G2(q2) = unbalance_nm·cos q2``
  (``G1 = 0``), for an optional gravity feed-forward (``gravity_ff``, off by default);
* a friction estimate ``F_i(v) = viscous_i·v + coulomb_i·tanh(v / 1 mrad/s)`` on the relative
  rate (documented for a friction feed-forward; no controller uses it by default);
* the gyro biases the power-up drift calibration measured, subtracted from the gyro
  rates by every controller's angle estimate (:class:`hil.controllers.base.InertialEstimator`).

Standard library and numpy only (a pure layer, like the rest of hil.controllers).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .checks import Pair, number, pair

__all__ = ["DspModel", "MassMatrix", "FRICTION_SMOOTHING_RAD_S"]

#: the velocity scale of the friction estimate's tanh (the plant's own smoothing, 1 mrad/s)
FRICTION_SMOOTHING_RAD_S = 1e-3


@dataclass(frozen=True)
class DspModel:
    """The controllers' nominal plant model (see the module docstring for the formulas).

    Attributes
    ----------
    m11_0_kg_m2, m11_cos_kg_m2, m11_cos2_kg_m2 : float
        Eq. 1's M11 = ½m1R1² + m2R1² + m2R1R2·cos q2 + ⅓m2R2²·cos² q2, term by term.
    m22_kg_m2 : float
        Eq. 1's M22 = ⅓m2R2².
    rotor_az_kg_m2, rotor_el_kg_m2 : float
        Reflected rotor inertia N²·Jm at the joint (elevation: at q2 = 0).
    unbalance_nm : float
        Static gravity moment not balanced by the equilibrator, at q2 = 0, N·m.
    coulomb_nm, viscous_nm_s_rad : (az, el)
        Friction estimate on the relative rates.
    gyro_bias_rad_s : (az, el)
        Gyro biases from the power-up drift calibration, subtracted from the gyro rates.
    """

    m11_0_kg_m2: float
    m11_cos_kg_m2: float
    m11_cos2_kg_m2: float
    m22_kg_m2: float
    rotor_az_kg_m2: float = 0.0
    rotor_el_kg_m2: float = 0.0
    unbalance_nm: float = 0.0
    coulomb_nm: Pair = (0.0, 0.0)
    viscous_nm_s_rad: Pair = (0.0, 0.0)
    gyro_bias_rad_s: Pair = (0.0, 0.0)

    def __post_init__(self) -> None:
        for name in ("m11_0_kg_m2", "m22_kg_m2"):
            object.__setattr__(self, name, number(f"model.{name}", getattr(self, name),
                                                  low=0.0))
        for name in ("m11_cos_kg_m2", "m11_cos2_kg_m2", "rotor_az_kg_m2", "rotor_el_kg_m2"):
            object.__setattr__(self, name, number(f"model.{name}", getattr(self, name),
                                                  low=0.0, strict=False))
        object.__setattr__(self, "unbalance_nm",
                           number("model.unbalance_nm", self.unbalance_nm))
        for name in ("coulomb_nm", "viscous_nm_s_rad"):
            object.__setattr__(self, name, pair(f"model.{name}", getattr(self, name),
                                                strict=False))
        object.__setattr__(self, "gyro_bias_rad_s",
                           pair("model.gyro_bias_rad_s", self.gyro_bias_rad_s, low=None))

    # ------------------------------------------------------------------ the formulas
    def mass_floats(self, q_az_rad: float, q_el_rad: float
                    ) -> tuple[float, float, float, float]:
        """``(M11, M12, M21, M22)``, kg·m², rotor inertia included (the per-tick path)."""
        c2 = math.cos(q_el_rad)
        m11 = self.m11_0_kg_m2 + self.m11_cos_kg_m2 * c2 + self.m11_cos2_kg_m2 * c2 * c2
        return (m11 + self.rotor_az_kg_m2, 0.0, 0.0, self.m22_kg_m2 + self.rotor_el_kg_m2)

    def mass_matrix(self) -> MassMatrix:
        """M(q) as the callable :class:`hil.controllers.base.NominalModel` takes."""
        return MassMatrix(self)

    def gravity(self, q: Any) -> np.ndarray:
        """``G(q) = [0, unbalance_nm·cos q2]``, N·m (still hull)."""
        return np.array([0.0, self.unbalance_nm * math.cos(float(np.asarray(q)[1]))])

    def friction_nm(self, axis: int, v_rad_s: float) -> float:
        """The friction estimate on one axis (0 az, 1 el) at relative rate ``v_rad_s``."""
        return (self.viscous_nm_s_rad[axis] * v_rad_s
                + self.coulomb_nm[axis] * math.tanh(v_rad_s / FRICTION_SMOOTHING_RAD_S))

    def inertia_at_zero(self) -> Pair:
        """``(M11(0), M22)`` with the rotors, kg·m²: what the learning rates are sized on."""
        m11, _, _, m22 = self.mass_floats(0.0, 0.0)
        return (m11, m22)

    def as_dict(self) -> dict[str, Any]:
        """Plain dict (pairs as lists) for summary.json and YAML."""
        return {k: list(v) if isinstance(v, tuple) else v
                for k, v in dataclasses.asdict(self).items()}


class MassMatrix:
    """``q (2,) -> M(q) (2, 2)`` of a :class:`DspModel`, with the allocation-free
    ``floats(q_az_rad, q_el_rad)`` the controllers' hot path asks for."""

    __slots__ = ("model", "floats")

    def __init__(self, model: DspModel) -> None:
        self.model = model
        self.floats = model.mass_floats

    def __call__(self, q: Any) -> np.ndarray:
        qa = np.asarray(q, dtype=float)
        m11, m12, m21, m22 = self.floats(float(qa[0]), float(qa[1]))
        return np.array([[m11, m12], [m21, m22]])
