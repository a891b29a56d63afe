"""The DSP's nominal model from a preset: derived from the nominal plant, or given.

A preset's ``model:`` section is the controllers' model (hil.controllers.model.DspModel)::

    model:
      base: bench            # derive every number from plant.params.BENCH (or: paper)
      unbalance_nm: 2600     # ... and override any of them (DspModel's fields)

Without a ``model:`` section (or without ``base``) the model is derived from the preset's
``plant_base``: the nominal platform the DSP was designed for. It is **never** derived from
the preset's ``plant:`` overrides nor from ``--mismatch``: those describe the plant as it
is (the truth), which a DSP does not know. So changing the plant in a preset changes what
the controllers face, not what they believe.

The derivation (:func:`model_from_plant`) reads the nominal plant as a designer would:

* inertias: the terms of Eq. 1's M(q) from the bodies, and the reflected rotor inertia
  N²·Jm (azimuth) and Jm·(2π·r(0)/lead)² (elevation, the cylinder's arm at q2 = 0);
* ``unbalance_nm``: the static gravity moment at q2 = 0 the equilibrator leaves,
  u·m2·g·l_cm (the whole m2·g·l_cm without an equilibrator);
* friction: the Coulomb and viscous coefficients of the nominal plant;
* ``gyro_bias_rad_s``: the nominal gyro biases, i.e. the power-up drift calibration
  measured them (README, "Where the code departs from the paper"; a residual bias is a
  ``--mismatch gyro_bias=...``).
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any

from hil.config.files import check_keys
from hil.controllers.model import DspModel
from hil.errors import ConfigError
from plant import actuators, dynamics
from plant.params import BENCH, PAPER, PlantParams

BASES: dict[str, PlantParams] = {"bench": BENCH, "paper": PAPER}
MODEL_KEYS = {"base"} | {f.name for f in dataclasses.fields(DspModel)}


def model_from_plant(params: PlantParams) -> DspModel:
    """The model a designer derives from the nominal plant ``params`` (module docstring)."""
    k = dynamics.coefficients(params)
    el = params.actuator.el
    if el.linkage is not None:
        r0 = actuators.torque_arm(math, 0.0, k.la, k.lb, k.phi0)[0]
        rotor_el = k.jm2 * r0 * r0  # Jm·(2π/lead)²·r(0)²
    else:
        rotor_el = k.jm2
    fa, fe = params.friction.az, params.friction.el
    return DspModel(
        m11_0_kg_m2=k.m11_0, m11_cos_kg_m2=k.b, m11_cos2_kg_m2=k.c, m22_kg_m2=k.c,
        rotor_az_kg_m2=k.jr1, rotor_el_kg_m2=rotor_el,
        unbalance_nm=k.grav_mass * k.g - k.eq_spring,  # G2 at q2 = 0, still hull
        coulomb_nm=(fa.coulomb_nm, fe.coulomb_nm),
        viscous_nm_s_rad=(fa.viscous_nm_s_rad, fe.viscous_nm_s_rad),
        gyro_bias_rad_s=(params.sensors.az.gyro_bias_rad_s, params.sensors.el.gyro_bias_rad_s),
    )


def model_from_section(data: Any, plant_base: str, path: Path) -> DspModel:
    """The ``model:`` section of the preset at ``path`` (None: derived from ``plant_base``)."""
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: model must be a mapping, got {type(data).__name__}")
    check_keys(data, MODEL_KEYS, "model", path)
    base = data.get("base", plant_base)
    if not isinstance(base, str) or base not in BASES:
        raise ConfigError(f"{path}: model.base must be one of {', '.join(BASES)}, got {base!r}")
    derived = model_from_plant(BASES[base])
    overrides = {k: tuple(v) if isinstance(v, list) else v
                 for k, v in data.items() if k != "base"}
    try:
        return dataclasses.replace(derived, **overrides)
    except (ValueError, TypeError) as exc:
        raise ConfigError(f"{path}: {exc}") from None
