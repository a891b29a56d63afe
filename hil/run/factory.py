"""Builds the pieces of a run from a preset and a scenario: the plant and the controller.

The offline simulator and both sides of the bridge build through here, so a run over the
bus and an offline run start from identical objects. The plant is the preset's plant with
its mismatch (the truth); the controller is built from the preset's ``model`` (the DSP's
own nominal model) and never sees the plant's parameters.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from hil.config.mismatch import apply_mismatch
from hil.config.preset import Preset
from hil.config.scenarios import Scenario
from hil.controllers import Controller, NominalModel, variants
from hil.controllers.model import DspModel
from hil.controllers.registry import ControllerEntry, ControllerLookupError, resolve
from hil.errors import ConfigError
from plant import Plant

if TYPE_CHECKING:
    from hil.fmi.plant_fmu import FmuPlant, FmuSource


def make_plant(preset: Preset, scenario: Scenario, seed: int = 0,
               plant_fmu: FmuSource | None = None) -> Plant | FmuPlant:
    """The plant of ``preset`` (with its ``mismatch`` applied: the truth) driven by the
    scenario's hull excitation; with ``plant_fmu`` (``--plant-fmu``, hil.fmi.plant_fmu) an
    instance of that FMU at the preset's tick instead, fed the hull where it has hull
    inputs (the preset's plant values and mismatch are then the FMU's business)."""
    if plant_fmu is not None:
        return plant_fmu.plant(preset.dt_s, scenario.excitation)
    params = apply_mismatch(preset.plant, preset.mismatch)
    return Plant(params, dt_s=preset.dt_s, excitation=scenario.excitation, seed=seed)


def nominal_model(model: DspModel) -> NominalModel:
    """The controllers' injected model, from the DSP's own numbers only (never a plant):
    M(q) with the rotor inertias, the static gravity moment for ``gravity_ff``, the gyro
    biases of the drift calibration and the friction estimate (``pid+level``)."""
    return NominalModel(mass_matrix=model.mass_matrix(), gravity=model.gravity,
                        gyro_bias_rad_s=model.gyro_bias_rad_s, friction=model.friction_nm)


def make_controller(preset: Preset, scenario: Scenario, name: str) -> Controller:
    """The software controller ``name`` with the preset's gains for this scenario.

    ``name`` resolves through hil/controllers/registry.py (a built-in, an entry point or
    ``module:Class``); its gains are the preset's ``controllers.<name>``, else its gains
    type's defaults. It reads ``preset.model`` (the DSP's nominal model), the gains and the
    rate: never ``preset.plant`` nor ``preset.mismatch`` (tests/hil/test_dsp_model.py
    checks it).
    """
    from hil import controllers

    entry = resolve_controller(name)
    gains = variants.preset_gains(preset.controllers, name)  # X+opt: X's without its own
    try:
        return controllers.make_controller(
            name, gains, scenario.reference, nominal_model(preset.model), preset.dt_s)
    except (ValueError, TypeError) as exc:
        if name not in preset.controllers:  # say what is missing, not which default failed
            raise ConfigError(
                f"{preset.path}: controllers.{name} is not in the preset (it gives "
                f"{', '.join(preset.controllers) or 'none'}) and the defaults are not enough: "
                f"{exc}") from None
        raise ConfigError(f"{preset.path}: {exc}") from None
    except Exception as exc:  # an outside class's constructor failed: one line, not a trace
        if entry.source == "built-in":
            raise
        raise ConfigError(f"--controller {name}: building it failed: "
                          f"{type(exc).__name__}: {exc}") from None


def make_dsp_controller(preset: Preset, scenario: Scenario, name: str, dsp_impl: str) -> Any:
    """Controller ``name`` as ``hil sim --dsp-impl`` runs it: the Python law (``python``)
    or its C port in the DSP kit's double build (``c``, hil.dspkit.controller)."""
    if dsp_impl == "python":
        return make_controller(preset, scenario, name)
    if dsp_impl != "c":
        raise ValueError(f"dsp_impl must be python or c, got {dsp_impl!r}")
    from hil.dspkit.controller import CController

    return CController(preset, scenario.reference, name, nominal_model)


def resolve_controller(name: str) -> ControllerEntry:
    """The registry row of ``name``; ``ConfigError("--controller ...")`` in one line."""
    try:
        return resolve(name)
    except ControllerLookupError as exc:
        raise ConfigError(f"--controller {exc}") from None
