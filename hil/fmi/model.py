"""What an exported FMU carries: the numbers :class:`plant.Plant` would run on.

:func:`export_model` takes a preset (with its mismatch applied, as hil.run.factory's
``make_plant`` does) and a scenario's hull motion, and returns an :class:`ExportModel`: the
coefficient block and the actuator rows plant/batch/c/batch_plant.c reads (computed here,
in Python, by the functions :class:`plant.batch.BatchPlant` uses: the C never recomputes a
law), the gyro biases, the hull motion as a table, and every value it was derived from, for
the model description's constants. Everything is fixed at export: a standalone FMU cannot
run numpy, so the road is synthesised here and carried as a table (resources/).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

from hil.config import scenarios
from hil.config.mismatch import Mismatch, apply_mismatch
from hil.config.preset import Preset
from hil.config.scenarios import Scenario
from plant.actuators import lag_decay
from plant.batch.native import ACTUATOR_ROWS
from plant.dynamics import Coefficients, Flags, coefficients, flags
from plant.excitation import HullMotion
from plant.params import PlantParams

__all__ = ["Constant", "ExportModel", "export_model", "plant_constants"]


@dataclass(frozen=True)
class Constant:
    """A value fixed at export, shown in the model description (variability constant).

    ``value`` is a float, int, bool or str; ``unit`` an FMI unit name or None."""

    name: str
    value: float | int | bool | str
    unit: str | None
    description: str


@dataclass(frozen=True)
class ExportModel:
    """One FMU's content (module docstring).

    Attributes
    ----------
    dt_s : the plant's tick (the FMU's default and smallest communication step), s
    flags : backlash / linkage (the model structure batch_plant.c branches on)
    coef : plant.dynamics.Coefficients of the plant, in their field order
    actuator : the rows of plant.batch.native.ACTUATOR_ROWS (limits, lag decays of h/2 and
        h, travel, encoder LSBs)
    gyro_bias_rad_s : (az, el) biases added to the gyros (their noise is not applied)
    hull : the hull motion, or None for a still hull
    constants : every value fixed at export (preset, mismatch, scenario), for the XML
    label : one line saying what was exported (preset, mismatch, scenario)
    duration_s : the scenario's run length (the default experiment's stop time), s
    """

    dt_s: float
    flags: Flags
    coef: Coefficients
    actuator: tuple[float, ...]
    gyro_bias_rad_s: tuple[float, float]
    hull: HullMotion | None
    constants: tuple[Constant, ...]
    label: str
    duration_s: float


def export_model(preset: Preset, scenario: Scenario) -> ExportModel:
    """The FMU of ``preset``'s plant (its mismatch applied) under ``scenario``'s hull."""
    params = apply_mismatch(preset.plant, preset.mismatch)
    dt = preset.dt_s
    az, el = params.actuator.az, params.actuator.el
    # the rows exactly as plant.batch.BatchPlant builds them for its C kernel
    rows = dict(tmax1=az.motor_torque_max_nm, tmax2=el.motor_torque_max_nm,
                fmax2=el.force_max_n, d1h=lag_decay(0.5 * dt, az.lag_s),
                d1f=lag_decay(1.0 * dt, az.lag_s), d2h=lag_decay(0.5 * dt, el.lag_s),
                d2f=lag_decay(1.0 * dt, el.lag_s), el_min=params.travel.el_min_rad,
                el_max=params.travel.el_max_rad, lsb1=params.sensors.az.encoder_lsb_rad,
                lsb2=params.sensors.el.encoder_lsb_rad)
    spec = scenario.spec
    consts = [Constant("dt_s", dt, "s", "the plant's tick: the FMU steps in whole ticks")]
    consts += plant_constants(params)
    consts += _mismatch_constants(preset.mismatch)
    consts.append(Constant("scenario", spec.name, None,
                           "the scenario whose hull motion was tabled at export"))
    consts += [Constant(*c) for c in scenarios.kind(spec.name).constants(spec)]
    hull = scenario.excitation
    if hull is not None:
        consts.append(Constant("hull.duration_s", hull.duration_s, "s",
                               "length of the hull table; past it the last sample is held "
                               "(as plant.Plant does)"))
    consts.insert(0, Constant("preset", preset.name, None, "the preset exported"))
    label = f"preset {preset.name}, mismatch {preset.mismatch.label()}, scenario {spec.label}"
    return ExportModel(dt_s=dt, flags=flags(params), coef=coefficients(params),
                       actuator=tuple(float(rows[r]) for r in ACTUATOR_ROWS),
                       gyro_bias_rad_s=(params.sensors.az.gyro_bias_rad_s,
                                        params.sensors.el.gyro_bias_rad_s),
                       hull=hull, constants=tuple(consts), label=label,
                       duration_s=float(scenario.duration_s))


# unit of a value by the suffix of its name (the house names carry units), longest first
_SUFFIX_UNITS = (("_nm_s_rad", "N.m.s/rad"), ("_nm_rad", "N.m/rad"), ("_kg_m2", "kg.m2"),
                 ("_rad_s", "rad/s"), ("_m_s2", "m/s2"), ("_nm", "N.m"), ("_kg", "kg"),
                 ("_rad", "rad"), ("_m", "m"), ("_n", "N"), ("_s", "s"))


def unit_of(name: str) -> str | None:
    """The FMI unit of a field called ``name`` (by its unit suffix), None if it has none."""
    for suffix, unit in _SUFFIX_UNITS:
        if name.endswith(suffix):
            return unit
    return None


def plant_constants(params: PlantParams) -> list[Constant]:
    """Every leaf value of ``params`` (after the mismatch), named by its dotted path under
    ``plant.``; fields that are None (no linkage) are left out."""
    out: list[Constant] = []

    def walk(obj: Any, path: str) -> None:
        for f in dataclasses.fields(obj):
            value = getattr(obj, f.name)
            name = f"{path}.{f.name}"
            if value is None:
                continue
            if dataclasses.is_dataclass(value):
                walk(value, name)
                continue
            if isinstance(value, float) and not math.isfinite(value):
                continue  # an unlimited bound: FMI has no literal for it
            note = ""
            if f.name == "gyro_noise_std_rad_s":
                note = " (not applied: the FMU's gyros are noise-free, bias only)"
            elif name == "plant.sensors.seed":
                note = " (the gyro noise seed; the FMU applies no noise)"
            out.append(Constant(name, value, unit_of(f.name), f"preset value{note}"))

    walk(params, "plant")
    return out


def _mismatch_constants(m: Mismatch) -> list[Constant]:
    return [Constant(f"mismatch.{k}", v, None, "factor on the plant's truth, already applied "
                     "to the plant values (hil/config/mismatch.py)")
            for k, v in m.as_dict().items()]
