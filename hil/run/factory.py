"""Builds the pieces of a run from a preset and a scenario: the plant and the controller.

The offline simulator and both sides of the bridge build through here, so a run over the
bus and an offline run start from identical objects.
"""

from __future__ import annotations

import math

import numpy as np

from hil.config.preset import Preset
from hil.config.scenarios import Scenario
from hil.controllers import Controller, GravityFn
from hil.errors import ConfigError
from plant import Plant, actuators, dynamics
from plant.params import PlantParams


def make_plant(preset: Preset, scenario: Scenario, seed: int = 0) -> Plant:
    """The plant of ``preset`` driven by the scenario's hull excitation."""
    return Plant(preset.plant, dt_s=preset.dt_s, excitation=scenario.excitation, seed=seed)


class NominalMass:
    """The controller's M(q) of Eq. 1 plus the reflected rotor inertia N^2*Jm.

    The reflected inertia is part of what the motor must accelerate; a model-based
    controller that left it out would under-drive the bench axes. For the paper-literal
    plant (ideal actuators) it is zero and the model is exactly the paper's M(q).
    Called with q it returns the (2, 2) array; ``floats`` gives the four entries without
    building arrays (the per-tick path of the controllers).
    """

    def __init__(self, params: PlantParams) -> None:
        self._params = params
        k = dynamics.coefficients(params)
        # elevation: the rotor turns at (2*pi/lead)*r(q2)*dq2, so it weighs Jm*(2*pi*r/lead)^2;
        # the model takes r at q2 = 0 (it varies by a few % over the travel)
        if params.actuator.el.linkage is not None:
            r0 = actuators.torque_arm(math, 0.0, k.la, k.lb, k.phi0)[0]
            self.jr_el = k.jm2 * r0 * r0
        else:
            self.jr_el = k.jm2
        self.jr_az = k.jr1
        self._k = k

    def __call__(self, q: np.ndarray) -> np.ndarray:
        return dynamics.mass_matrix(q, self._params) + np.diag([self.jr_az, self.jr_el])

    def floats(self, q_az_rad: float, q_el_rad: float) -> tuple[float, float, float, float]:
        m11, m12, m21, m22 = dynamics.mass_entries(q_el_rad, self._k)  # Eq. 1's M(q)
        return (m11 + self.jr_az, m12, m21, m22 + self.jr_el)


def nominal_model(params: PlantParams) -> tuple[NominalMass, GravityFn | None]:
    """(mass-matrix model, gravity model or None) for the controllers."""
    return NominalMass(params), None


def make_controller(preset: Preset, scenario: Scenario, name: str) -> Controller:
    """The software controller ``name`` with the preset's gains for this scenario."""
    from hil import controllers

    if name not in controllers.NAMES:
        raise ConfigError(f"--controller must be one of {', '.join(controllers.NAMES)}, "
                          f"got {name!r}")
    gains = preset.controllers.get(name, {})
    mass, gravity = nominal_model(preset.plant)
    try:
        return controllers.make_controller(
            name, gains, scenario.reference, mass, preset.dt_s, gravity=gravity
        )
    except (ValueError, TypeError) as exc:
        raise ConfigError(f"{preset.path}: {exc}") from None
