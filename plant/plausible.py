"""Plausible ranges of the physical parameters: what a tank's gun stabilizer can have.

:mod:`plant.params` refuses what cannot be simulated (a negative mass, an efficiency above
1); this module flags what can be simulated but is not a tank (``m1_kg: 1e300`` runs, and
its μθ of 8.8e-297 mrad means nothing). Each :class:`Range` holds a dotted key of
:class:`~plant.params.PlantParams`, its bounds, its unit and why; where no better bound is
known the bounds are 10x either way of the bench's value (BENCH, plant/params.py), and 0 or
inf stay allowed where they mean "ideal" or "none" (the PAPER preset's ideal actuators and
sensors). docs/plant.md's table "Plausible ranges" is :func:`markdown_table`'s output
(tests/plant/test_plant_plausible.py holds them equal).

The caller decides whether an implausible plant may run: :func:`check_plausible` raises
:class:`ImplausibleError` unless ``allow`` (the command line's ``--allow-implausible``, a
preset's ``allow_implausible: true``), and returns what it found either way so the caller
can say it.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass
from operator import attrgetter
from typing import Any

from plant.params import ParamError, PlantParams

__all__ = ["RANGES", "Finding", "ImplausibleError", "Range", "check_plausible", "findings",
           "markdown_table"]

INF = math.inf
AXES = ("az", "el")


@dataclass(frozen=True)
class Range:
    """``low <= value <= high`` (or one of ``also``) is plausible for ``key``.

    ``key`` is dotted; ``*`` stands for each axis (az, el). ``when``: the row applies only
    when that dotted key is truthy (a disabled backlash's stiffness is not used).
    """

    key: str
    low: float
    high: float
    unit: str
    reason: str
    also: tuple[float, ...] = ()
    when: str | None = None

    def holds(self, value: float) -> bool:
        return self.low <= value <= self.high or value in self.also

    def describe(self) -> str:
        """``[520, 52000] kg`` (with ``or inf`` / ``or 0`` where those are allowed)."""
        unit = f" {self.unit}" if self.unit else ""
        extra = "".join(f" or {x:g}" for x in self.also)
        return f"[{self.low:g}, {self.high:g}]{unit}{extra}"


def _tenfold(key: str, bench: float, unit: str, what: str, **kw: Any) -> Range:
    return Range(key, bench / 10, bench * 10, unit,
                 f"{what}: 10x either way of the bench's {bench:g}", **kw)


def _up_to_tenfold(key: str, bench: float, unit: str, what: str, none: str = "none",
                   **kw: Any) -> Range:
    return Range(key, 0.0, bench * 10, unit,
                 f"{what}: 0 = {none} (the paper); up to 10x the bench's {bench:g}", **kw)


_BACKLASH = "actuator.az.backlash.enabled"
_LINKAGE = "actuator.el.linkage"

#: the table: one row per parameter (``*``: each axis), in PlantParams' order
RANGES: tuple[Range, ...] = (
    _tenfold("body.m1_kg", 5200.0, "kg", "the turret (Eq. 1's disc)"),
    _tenfold("body.m2_kg", 2088.15, "kg", "the gun (Eq. 1's rod)"),
    _tenfold("body.r1_m", 1.05, "m", "the turret's radius"),
    Range("body.r2_m", 0.512, 15.0, "m", "gun length: 10x below the paper's 5.12; above, "
          "15 m is over twice a 120 mm L/55 tube (6.6 m)"),
    Range("body.g_m_s2", 0.0, 20.0, "m/s²", "gravity: 0 turns it off (a test); 20 is about "
          "twice Earth's 9.81"),
    _up_to_tenfold("friction.*.viscous_nm_s_rad", 200.0, "N·m·s/rad",
                   "viscous friction (the bench's azimuth)"),
    _up_to_tenfold("friction.*.coulomb_nm", 600.0, "N·m",
                   "Coulomb friction (the bench's azimuth; PAPER-NOTES 10²–10³ N·m)"),
    _up_to_tenfold("friction.*.static_nm", 900.0, "N·m",
                   "static friction (the bench's azimuth)"),
    Range("friction.*.stribeck_rad_s", 1e-3, 0.1, "rad/s", "Stribeck velocity: 10x either "
          "way of the bench's 0.01; inf = the static level at every speed", also=(INF,)),
    _tenfold("friction.*.smoothing_rad_s", 1e-3, "rad/s",
             "the tanh that stands for sgn at v = 0"),
    Range("actuator.az.gear_ratio", 1.0, 5000.0, "", "azimuth reducer: 1 = direct drive "
          "(the paper); up to 10x the bench's 500"),
    Range("actuator.az.efficiency", 0.09, 1.0, "", "reducer efficiency: 10x below the "
          "bench's 0.9; 1 = lossless (the paper)"),
    _up_to_tenfold("actuator.az.rotor_inertia_kg_m2", 0.01, "kg·m²", "azimuth motor rotor"),
    Range("actuator.az.motor_torque_max_nm", 11.0, 1100.0, "N·m", "azimuth motor torque: 10x "
          "either way of the bench's 110; inf = unlimited (the paper)", also=(INF,)),
    _up_to_tenfold("actuator.az.lag_s", 1.5e-3, "s", "current-loop lag (PAPER-NOTES 1–2 ms)"),
    _up_to_tenfold("actuator.az.backlash.half_gap_rad", 5e-4, "rad",
                   "backlash half gap, when enabled", when=_BACKLASH),
    _tenfold("actuator.az.backlash.stiffness_nm_rad", 2e7, "N·m/rad",
             "shaft stiffness, when backlash is enabled", when=_BACKLASH),
    _up_to_tenfold("actuator.az.backlash.damping_nm_s_rad", 2e4, "N·m·s/rad",
                   "shaft damping, when backlash is enabled", when=_BACKLASH),
    _tenfold("actuator.el.lead_m", 0.01, "m", "ball-screw lead, with a linkage",
             when=_LINKAGE),
    Range("actuator.el.screw_efficiency", 0.09, 1.0, "", "screw efficiency: 10x below the "
          "bench's 0.9; 1 = lossless (the paper)"),
    _up_to_tenfold("actuator.el.rotor_inertia_kg_m2", 0.005, "kg·m²",
                   "elevation motor rotor and screw"),
    Range("actuator.el.motor_torque_max_nm", 15.0, 1500.0, "N·m", "elevation motor torque: "
          "10x either way of the bench's 150; inf = unlimited (the paper)", also=(INF,)),
    Range("actuator.el.force_max_n", 8000.0, 800_000.0, "N", "cylinder force rating, with a "
          "linkage: 10x either way of the bench's 80 000; inf = unlimited", also=(INF,),
          when=_LINKAGE),
    _up_to_tenfold("actuator.el.lag_s", 1.5e-3, "s", "current-loop lag (PAPER-NOTES 1–2 ms)"),
    _tenfold("actuator.el.linkage.a_m", 0.52, "m", "cylinder's point on the gun",
             when=_LINKAGE),
    _tenfold("actuator.el.linkage.b_m", 1.30, "m", "cylinder's point on the turret",
             when=_LINKAGE),
    Range("travel.el_min_rad", -math.pi / 2, math.pi / 2, "rad", "lower end stop: between "
          "straight down and straight up (the bench's −9°); −inf = none", also=(-INF,)),
    Range("travel.el_max_rad", -math.pi / 2, math.pi / 2, "rad", "upper end stop: between "
          "straight down and straight up (the bench's +20°); inf = none", also=(INF,)),
    Range("sensors.*.encoder_bits", 8, 32, "bit/rev", "encoder resolution: 0 = ideal; the "
          "bench's 20 (PAPER-NOTES 20–24); 8 bits is 25 mrad a step, 32 is 1.5 nrad",
          also=(0,)),
    _up_to_tenfold("sensors.*.gyro_noise_std_rad_s", 4.6e-4, "rad/s",
                   "gyro noise per sample (the bench's FOG class)", none="ideal"),
    Range("sensors.*.gyro_bias_rad_s", -2.4e-4, 2.4e-4, "rad/s", "gyro bias: 0 = none (the "
          "paper); 10x the bench's 2.4e-5 (5 °/h) either sign"),
    Range("disturbance.tau_az_nm", -5e5, 5e5, "N·m", "constant τd: 0 = none (both presets); "
          "10x the bench's larger joint limit (azimuth, 49.5 kN·m) either sign"),
    Range("disturbance.tau_el_nm", -5e5, 5e5, "N·m", "constant τd: 0 = none (both presets); "
          "10x the bench's larger joint limit (azimuth, 49.5 kN·m) either sign"),
)


@dataclass(frozen=True)
class Finding:
    """One parameter outside its plausible range."""

    key: str
    value: float
    range: Range

    def message(self) -> str:
        unit = f" {self.range.unit}" if self.range.unit else ""
        return (f"{self.key} = {self.value:g}{unit} is outside the plausible range "
                f"{self.range.describe()} ({self.range.reason})")


class ImplausibleError(ParamError):
    """A parameter outside its plausible range (``finding``; ``findings``: all of them)."""

    def __init__(self, found: list[Finding]) -> None:
        first = found[0]
        super().__init__(first.key, first.message().removeprefix(first.key + " "))
        self.finding = first
        self.findings = found


def _expand(key: str) -> Iterator[str]:
    if "*" in key:
        for axis in AXES:
            yield key.replace("*", axis)
    else:
        yield key


#: (row, its condition's getter or None, [(key, getter)]): read once per case of a sweep,
#: so the dotted keys are resolved here, not per call
_CHECKS = tuple((row, attrgetter(row.when) if row.when else None,
                 tuple((key, attrgetter(key)) for key in _expand(row.key))) for row in RANGES)


def findings(params: PlantParams) -> list[Finding]:
    """Every parameter of ``params`` outside its range, in :data:`RANGES` order."""
    out = []
    for row, when, keys in _CHECKS:
        if when is not None and not when(params):
            continue
        for key, get in keys:
            value = get(params)
            if not row.holds(value):
                out.append(Finding(key, float(value), row))
    return out


def check_plausible(params: PlantParams, allow: bool = False) -> list[Finding]:
    """What :func:`findings` finds; :class:`ImplausibleError` for the first unless ``allow``."""
    found = findings(params)
    if found and not allow:
        raise ImplausibleError(found)
    return found


def markdown_table() -> str:
    """docs/plant.md's table of the ranges (one row per :data:`RANGES` entry)."""
    lines = ["| parameter | plausible | why |", "|---|---|---|"]
    for row in RANGES:
        key = row.key.replace("*", "{az,el}")
        when = f" (when `{row.when}`)" if row.when else ""
        lines.append(f"| `{key}`{when} | {row.describe()} | {row.reason} |")
    return "\n".join(lines) + "\n"
