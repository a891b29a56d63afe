"""The plant-parameter hook of a sweep: how one case's plant differs from the preset's.

**Provisional.** The DSP-model issue brings the controllers their own nominal model and a
typed ``--mismatch inertia=..,friction=..,unbalance=..[,lag=..,gyro_bias=..]`` in hil/config;
once that is merged, :class:`Mismatch` and :func:`mismatched_params` are to be replaced by
it (the sweep passes the factor values through unchanged). Until then the controllers keep
the preset's plant as their model (hil.run.factory.nominal_model) and the mismatch is
applied to the simulated plant, which is the same relative error.

Each factor scales plant parameters of :class:`plant.params.PlantParams`:

- ``inertia``: both body masses and both rotor inertias (so M(q), the gun's weight and the
  spring equilibrator sized for it scale together; the residual unbalance fraction stays);
- ``friction``: viscous, Coulomb and static friction of both axes;
- ``unbalance``: the equilibrator's residual unbalance fraction (the result must stay <= 1);
- ``lag``: the current-loop lag of both drives;
- ``gyro_bias``: rad/s added to the bias of both gyros.

``gyro_noise_scale`` (a separate factor) scales the gyros' white-noise standard deviation.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from plant.params import PlantParams

__all__ = ["MISMATCH_KEYS", "Mismatch", "mismatched_params", "sensor_scaled_params"]

MISMATCH_KEYS = ("inertia", "friction", "unbalance", "lag", "gyro_bias")


@dataclass(frozen=True)
class Mismatch:
    """Scale factors (dimensionless, 1 = the preset's plant) and an added gyro bias, rad/s."""

    inertia: float = 1.0
    friction: float = 1.0
    unbalance: float = 1.0
    lag: float = 1.0
    gyro_bias: float = 0.0

    def __post_init__(self) -> None:
        for name in MISMATCH_KEYS:
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ValueError(f"mismatch.{name} must be a finite number, got {v!r}")
            object.__setattr__(self, name, float(v))
        if not self.inertia > 0:
            raise ValueError(f"mismatch.inertia must be > 0, got {self.inertia!r}")
        for name in ("friction", "unbalance", "lag"):
            if getattr(self, name) < 0:
                raise ValueError(f"mismatch.{name} must be >= 0, got {getattr(self, name)!r}")

    @property
    def is_none(self) -> bool:
        return self == Mismatch()


def mismatched_params(base: PlantParams, m: Mismatch) -> PlantParams:
    """``base`` with the mismatch ``m`` applied (``base`` itself when there is none).

    Raises ``ValueError`` naming the factor when the result is not a valid plant.
    """
    if m.is_none:
        return base
    r = dataclasses.replace
    body = r(base.body, m1_kg=base.body.m1_kg * m.inertia, m2_kg=base.body.m2_kg * m.inertia)
    fr = {}
    for ax in ("az", "el"):
        a = getattr(base.friction, ax)
        fr[ax] = r(a, viscous_nm_s_rad=a.viscous_nm_s_rad * m.friction,
                   coulomb_nm=a.coulomb_nm * m.friction, static_nm=a.static_nm * m.friction)
    act = base.actuator
    az = r(act.az, rotor_inertia_kg_m2=act.az.rotor_inertia_kg_m2 * m.inertia,
           lag_s=act.az.lag_s * m.lag)
    el = r(act.el, rotor_inertia_kg_m2=act.el.rotor_inertia_kg_m2 * m.inertia,
           lag_s=act.el.lag_s * m.lag)
    unb = base.equilibrator.unbalance * m.unbalance
    if unb > 1.0:
        raise ValueError(f"mismatch.unbalance {m.unbalance:g} makes the residual unbalance "
                         f"{unb:g}, more than 1")
    s = base.sensors
    sensors = r(s, az=r(s.az, gyro_bias_rad_s=s.az.gyro_bias_rad_s + m.gyro_bias),
                el=r(s.el, gyro_bias_rad_s=s.el.gyro_bias_rad_s + m.gyro_bias))
    return r(base, body=body, friction=r(base.friction, **fr),
             actuator=r(act, az=az, el=el),
             equilibrator=r(base.equilibrator, unbalance=unb), sensors=sensors)


def sensor_scaled_params(base: PlantParams, gyro_noise_scale: float) -> PlantParams:
    """``base`` with both gyros' noise standard deviations times ``gyro_noise_scale``."""
    if gyro_noise_scale == 1.0:
        return base
    r = dataclasses.replace
    s = base.sensors
    return r(base, sensors=r(
        s, az=r(s.az, gyro_noise_std_rad_s=s.az.gyro_noise_std_rad_s * gyro_noise_scale),
        el=r(s.el, gyro_noise_std_rad_s=s.el.gyro_noise_std_rad_s * gyro_noise_scale)))
