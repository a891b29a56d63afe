"""Parameter spreads for Monte-Carlo batches: N copies of one parameter set, perturbed."""

from __future__ import annotations

import dataclasses

import numpy as np

from plant.params import PlantParams


def spread_params(base: PlantParams, n: int, rel: float = 0.3, seed: int = 0) -> list[PlantParams]:
    """``n`` copies of ``base`` with masses, friction and rotor inertias each multiplied by
    an independent uniform factor in [1 − rel, 1 + rel]."""
    if not 0 <= rel < 1:
        raise ValueError(f"rel must be in [0, 1), got {rel!r}")
    rng = np.random.default_rng(seed)

    def f() -> float:
        return float(rng.uniform(1.0 - rel, 1.0 + rel))

    out = []
    for _ in range(n):
        body = dataclasses.replace(base.body, m1_kg=base.body.m1_kg * f(),
                                   m2_kg=base.body.m2_kg * f())
        fr = {}
        for ax in ("az", "el"):
            a = getattr(base.friction, ax)
            s = f()
            fr[ax] = dataclasses.replace(a, viscous_nm_s_rad=a.viscous_nm_s_rad * f(),
                                         coulomb_nm=a.coulomb_nm * s, static_nm=a.static_nm * s)
        act = base.actuator
        az = dataclasses.replace(act.az, rotor_inertia_kg_m2=act.az.rotor_inertia_kg_m2 * f())
        el = dataclasses.replace(act.el, rotor_inertia_kg_m2=act.el.rotor_inertia_kg_m2 * f())
        out.append(dataclasses.replace(
            base, body=body, friction=dataclasses.replace(base.friction, **fr),
            actuator=dataclasses.replace(act, az=az, el=el)))
    return out
