"""Plant/model mismatch: ``--mismatch inertia=1.3,friction=2,unbalance=3`` (or YAML).

The factors scale the **plant** (the truth) and nothing else: the controllers keep the
preset's nominal model (hil/config/model.py), as a DSP keeps the model in its firmware.
Each factor is > 0 and multiplies the preset's plant (after its ``plant:`` overrides):

``inertia = k``
    every mass (m1, m2) and both rotor inertias × k, so the inertia each motor sees,
    M(q) + Jr, is k times the nominal at every q (M is linear in the masses). The
    equilibrator's residual unbalance fraction is divided by k, so the **static gravity
    moment** u·m2·g·l_cm·cos q2 stays the nominal one; what does scale with the gun's mass
    is the moment of the hull's vertical acceleration on it (m2·l_cm·a_z) and the
    Coriolis terms, as they would on a heavier gun.
``unbalance = k``
    the static gravity moment the equilibrator leaves × k (the residual fraction u × k;
    with ``inertia`` too, u × unbalance / inertia).
``friction = k``
    viscous, Coulomb and static friction of both axes × k (the Stribeck and smoothing
    velocities stay).
``lag = k``
    both current-loop lag time constants × k.
``gyro_bias = k``
    both gyro biases × k. The DSP's drift calibration (model.gyro_bias_rad_s) stays, so
    (k − 1)·bias is left uncompensated.

A plant without an equilibrator is treated as one with u = 1: ``unbalance / inertia`` other
than 1 then adds a spring equilibrator leaving that fraction. The resulting fraction must
stay in [0, 1] (an equilibrator cannot push the gun up).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

from hil.config.files import check_keys, key_values, load_yaml, require_file
from hil.errors import ConfigError
from paramspec import SpecError, from_text, param, specs, validate
from plant.params import PlantParams

FLAG = "--mismatch"


def _factor(doc: str) -> Any:
    """A factor on the plant: > 0, below 1e6 (a plant a million times off is a typo)."""
    return param(1.0, low=0.0, low_strict=True, high=1e6, high_strict=True,
                 hint="a factor on the plant", doc=doc)


@dataclass(frozen=True)
class Mismatch:
    """Factors on the plant's truth (module docstring); all 1 = the nominal plant. Each is
    one paramspec declaration (its check, its row in docs/parameters.md)."""

    inertia: float = _factor("every mass and rotor inertia × k (the static gravity moment "
                             "kept: the residual unbalance ÷ k)")
    friction: float = _factor("viscous, Coulomb and static friction of both axes × k")
    unbalance: float = _factor("the static gravity moment the equilibrator leaves × k")
    lag: float = _factor("both current-loop lag time constants × k")
    gyro_bias: float = _factor("both gyro biases × k (the DSP's drift calibration stays)")

    def __post_init__(self) -> None:
        validate(self)

    @property
    def nominal(self) -> bool:
        return all(getattr(self, f.name) == 1.0 for f in fields(self))

    def as_dict(self) -> dict[str, float]:
        return {f.name: getattr(self, f.name) for f in fields(self)}

    def label(self) -> str:
        """``nominal`` or the factors that differ from 1, e.g. ``inertia=1.3,friction=2``."""
        if self.nominal:
            return "nominal"
        return ",".join(f"{f.name}={getattr(self, f.name):g}" for f in fields(self)
                        if getattr(self, f.name) != 1.0)


NOMINAL = Mismatch()
#: the flag's and the files' keys: the declared fields
MISMATCH_KEYS = tuple(specs(Mismatch))


def _build(values: dict[str, Any], where: str) -> Mismatch:
    try:
        return Mismatch(**values)
    except SpecError as exc:
        raise ConfigError(f"{where}{exc}") from None


def parse_mismatch(text: str | None) -> Mismatch:
    """``key=value,key=value`` or a YAML file of the same keys -> Mismatch; one-line errors
    (``ConfigError``, exit code 2) naming the flag and the key, in paramspec's form
    (``--mismatch inertia must be in (0, 1e+06) (a factor on the plant), got 0.0``)."""
    if not text:
        return NOMINAL
    if text.endswith((".yaml", ".yml")):
        path = require_file(Path(text), "mismatch")
        return mismatch_from_dict(load_yaml(path), path)
    declared = specs(Mismatch)
    return _build({key: from_text(declared[key], value)
                   for key, value in key_values(text, FLAG, MISMATCH_KEYS)}, f"{FLAG} ")


def mismatch_from_dict(data: Any, path: Path) -> Mismatch:
    """A preset's ``mismatch:`` section (or a mismatch YAML file) -> Mismatch; errors name
    the file and the dotted key (``mismatch.inertia``)."""
    if data is None:
        return NOMINAL
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: mismatch must be a mapping, got {type(data).__name__}")
    check_keys(data, MISMATCH_KEYS, "mismatch", path)
    return _build(dict(data), f"{path}: mismatch.")


def apply_mismatch(params: PlantParams, m: Mismatch) -> PlantParams:
    """The plant ``params`` with the factors of ``m`` applied (module docstring)."""
    if m.nominal:
        return params
    rep = dataclasses.replace
    body = rep(params.body, m1_kg=params.body.m1_kg * m.inertia,
               m2_kg=params.body.m2_kg * m.inertia)
    fr = params.friction
    friction = rep(fr, az=_scale_friction(fr.az, m.friction), el=_scale_friction(fr.el, m.friction))
    act = params.actuator
    az = rep(act.az, rotor_inertia_kg_m2=act.az.rotor_inertia_kg_m2 * m.inertia,
             lag_s=act.az.lag_s * m.lag)
    el = rep(act.el, rotor_inertia_kg_m2=act.el.rotor_inertia_kg_m2 * m.inertia,
             lag_s=act.el.lag_s * m.lag)
    eq = params.equilibrator
    u0 = eq.unbalance if eq.enabled else 1.0
    u = u0 * m.unbalance / m.inertia
    if not 0.0 <= u <= 1.0:
        raise ConfigError(
            f"--mismatch unbalance / inertia = {m.unbalance:g} / {m.inertia:g} leaves a residual "
            f"unbalance fraction {u:.3g} (nominal {u0:g}); it must stay in [0, 1]")
    if u != u0:
        eq = rep(eq, enabled=True, unbalance=u) if eq.enabled else rep(
            eq, enabled=True, unbalance=u, kind="spring")
    sn = params.sensors
    sensors = rep(sn, az=rep(sn.az, gyro_bias_rad_s=sn.az.gyro_bias_rad_s * m.gyro_bias),
                  el=rep(sn.el, gyro_bias_rad_s=sn.el.gyro_bias_rad_s * m.gyro_bias))
    return rep(params, body=body, friction=friction, actuator=rep(act, az=az, el=el),
               equilibrator=eq, sensors=sensors)


def _scale_friction(f: Any, k: float) -> Any:
    return dataclasses.replace(f, viscous_nm_s_rad=f.viscous_nm_s_rad * k,
                               coulomb_nm=f.coulomb_nm * k, static_nm=f.static_nm * k)
