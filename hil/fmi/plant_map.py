"""Which of an FMU's variables serve as the plant's ports, in which unit: ``--plant-map``.

A plant FMU needs the ports of :data:`REQUIRED` (torque in; encoders and gyros out) and may
have those of :data:`OPTIONAL` (the true angles, relative angles, applied torques, hull
motion, counters). By default a port is the FMU variable of the same name (the names of
``hil fmu-export``, hil/fmi/variables.py); ``--plant-map MAP.yaml`` renames them::

    tau_az_cmd: TurretTorqueDemand     # port: the FMU's variable name
    q_az_enc: turret.encoder.phi
    theta_az: null                     # the FMU has none: do not look for one

A hull port (``hull_yaw`` ... ``hull_accel_z``) whose variable is an *input* is fed the
scenario's hull motion; one that is an *output* is the hull the FMU applies itself.

Units come from the model description: a variable's unit is converted to the port's SI unit
through its ``<BaseUnit>`` (factor and offset; e.g. ``deg`` -> ``rad``), and said; a unit of
another dimension, or one neither defined there nor in :data:`KNOWN_UNITS`, is refused. Every
refusal is one :class:`~hil.errors.ConfigError` line naming the FMU and what is missing.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hil.errors import ConfigError

__all__ = ["HULL_PORTS", "KNOWN_UNITS", "OPTIONAL", "PORT_UNITS", "REQUIRED", "Binding",
           "PortVar", "bind", "read_map"]

#: port -> its SI unit (FMI unit name); inputs first
PORT_UNITS: dict[str, str | None] = {
    "tau_az_cmd": "N.m", "tau_el_cmd": "N.m",
    "q_az_enc": "rad", "q_el_enc": "rad", "omega_az_gyro": "rad/s", "omega_el_gyro": "rad/s",
    "theta_az": "rad", "theta_el": "rad", "q_az": "rad", "q_el": "rad",
    "tau_az_applied": "N.m", "tau_el_applied": "N.m",
    "hull_yaw": "rad", "hull_yaw_rate": "rad/s", "hull_yaw_acc": "rad/s2",
    "hull_pitch": "rad", "hull_pitch_rate": "rad/s", "hull_pitch_acc": "rad/s2",
    "hull_accel_z": "m/s2",
    "saturations_az": None, "saturations_el": None, "end_stop_hits": None,
}
INPUTS = ("tau_az_cmd", "tau_el_cmd")
REQUIRED = INPUTS + ("q_az_enc", "q_el_enc", "omega_az_gyro", "omega_el_gyro")
HULL_PORTS = ("hull_yaw", "hull_yaw_rate", "hull_yaw_acc", "hull_pitch", "hull_pitch_rate",
              "hull_pitch_acc", "hull_accel_z")  # the order of plant.Plant's hull tuple
COUNTERS = ("saturations_az", "saturations_el", "end_stop_hits")
OPTIONAL = tuple(p for p in PORT_UNITS if p not in REQUIRED)

_RAD = {"rad": 1}
#: units understood when an FMU uses one without defining it: name -> (exponents, factor)
KNOWN_UNITS: dict[str, tuple[dict[str, int], float]] = {
    "rad": (_RAD, 1.0), "deg": (_RAD, math.pi / 180.0),
    "rad/s": ({"rad": 1, "s": -1}, 1.0), "deg/s": ({"rad": 1, "s": -1}, math.pi / 180.0),
    "rad/s2": ({"rad": 1, "s": -2}, 1.0), "deg/s2": ({"rad": 1, "s": -2}, math.pi / 180.0),
    "N.m": ({"kg": 1, "m": 2, "s": -2}, 1.0), "Nm": ({"kg": 1, "m": 2, "s": -2}, 1.0),
    "N*m": ({"kg": 1, "m": 2, "s": -2}, 1.0), "kN.m": ({"kg": 1, "m": 2, "s": -2}, 1e3),
    "m/s2": ({"m": 1, "s": -2}, 1.0), "1": ({}, 1.0),
}
_DIMS = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")
_REALS = ("Real", "Float64", "Float32")
_INTS = ("Integer", "Int32", "Int64", "Int16", "Int8", "UInt32", "UInt64", "UInt16", "UInt8")


@dataclass(frozen=True)
class PortVar:
    """One port bound to an FMU variable: SI = ``factor`` * FMU value + ``offset``."""

    port: str
    name: str  # the FMU's variable name
    vr: int
    kind: str  # "real", or the integer type of a counter (Integer, Int64, ...)
    causality: str  # input | output
    factor: float = 1.0
    offset: float = 0.0


@dataclass(frozen=True)
class Binding:
    """The ports an FMU serves: inputs (torques, hull inputs), outputs, and notes saying
    every conversion and every port it lacks (for summary.json's ``plant_fmu``)."""

    ports: dict[str, PortVar]
    notes: tuple[str, ...]

    def has(self, port: str, causality: str | None = None) -> bool:
        p = self.ports.get(port)
        return p is not None and (causality is None or p.causality == causality)


def read_map(path: Path | None) -> dict[str, str | None]:
    """``MAP.yaml``: port -> FMU variable name (or null: the FMU has no such port)."""
    if path is None:
        return {}
    import yaml

    where = f"--plant-map {path}"
    try:
        data = yaml.safe_load(Path(path).read_text())
    except OSError as exc:
        raise ConfigError(f"{where}: cannot read it: {exc.strerror or exc}") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        at = f" (line {mark.line + 1})" if mark is not None else ""
        raise ConfigError(f"{where}: not valid YAML{at}") from None
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise ConfigError(f"{where}: must be a mapping port: FMU variable name, got "
                          f"{type(data).__name__}")
    out: dict[str, str | None] = {}
    for port, name in data.items():
        if port not in PORT_UNITS:
            raise ConfigError(f"{where}: {port!r} is no plant port (ports: "
                              f"{', '.join(PORT_UNITS)})")
        if port in REQUIRED and name is None:
            raise ConfigError(f"{where}: {port} is required (torque in; encoders and gyros "
                              "out), it cannot be null")
        if name is not None and not isinstance(name, str):
            raise ConfigError(f"{where}: {port} must name an FMU variable (a string) or be "
                              f"null, got {name!r}")
        out[str(port)] = name
    return out


def _unit_of(v: Any) -> str | None:
    unit = getattr(v, "unit", None)
    if unit is None and getattr(v, "declaredType", None) is not None:
        unit = v.declaredType.unit
    return unit


def _conversion(fmu: str, port: str, var: Any, units: dict[str, Any]) -> tuple[float, float,
                                                                              str | None]:
    """(factor, offset, note) taking ``var``'s unit to the port's SI unit."""
    want = PORT_UNITS[port]
    unit = _unit_of(var)
    if want is None or unit is None or unit == want:
        note = None
        if want is not None and unit is None:
            note = f"{port} = {var.name}: no unit declared, taken as {want}"
        return 1.0, 0.0, note
    want_dims = KNOWN_UNITS.get(want, ({}, 1.0))[0]
    defined = units.get(unit)
    if defined is not None and defined.baseUnit is not None:
        b = defined.baseUnit
        dims = {d: int(getattr(b, d, 0)) for d in _DIMS if getattr(b, d, 0)}
        factor, offset = float(b.factor), float(b.offset)
    elif unit in KNOWN_UNITS:
        dims, factor = KNOWN_UNITS[unit]
        offset = 0.0
    else:
        raise ConfigError(f"{fmu}: {var.name} (the {port} port) has unit {unit!r}, which its "
                          "model description does not define and hil does not know: give it "
                          f"a <BaseUnit> or use {want}")
    if dims != want_dims:
        raise ConfigError(f"{fmu}: {var.name} (the {port} port) is in {unit}, not convertible "
                          f"to {want}: another dimension")
    if factor == 1.0 and offset == 0.0:
        return 1.0, 0.0, None
    return factor, offset, (f"{port} = {var.name}: converted from {unit} to {want} "
                            f"(x {factor:.17g})")


def bind(fmu: str, md: Any, names: dict[str, str | None]) -> Binding:
    """The ports of the FMU whose model description is ``md`` (FMPy's), with the map
    ``names``; ConfigError (one line) for a port it lacks or cannot serve."""
    by_name = {v.name: v for v in md.modelVariables}
    units = {u.name: u for u in (md.unitDefinitions or [])}
    ports: dict[str, PortVar] = {}
    notes: list[str] = []
    for port in PORT_UNITS:
        name = names.get(port, port)
        given = port in names
        if name is None:
            notes.append(f"{port}: none (--plant-map says null)")
            continue
        var = by_name.get(name)
        if var is None:
            if port in REQUIRED or given:
                how = ("mapped by --plant-map" if given
                       else "give --plant-map if it has another name")
                raise ConfigError(f"{fmu}: no variable {name!r} for the {port} port ({how})")
            continue
        ports[port] = _port_var(fmu, port, var, units, notes)
    _say_missing(ports, notes)
    return Binding(ports=ports, notes=tuple(notes))


def _port_var(fmu: str, port: str, var: Any, units: dict[str, Any],
              notes: list[str]) -> PortVar:
    want_in = port in INPUTS
    causality = var.causality
    ok = ("input",) if want_in else ("input", "output") if port in HULL_PORTS else ("output",)
    if causality not in ok:
        raise ConfigError(f"{fmu}: {var.name} (the {port} port) has causality {causality!r}, "
                          f"it must be {' or '.join(ok)}")
    if port in COUNTERS:
        if var.type not in _INTS:
            raise ConfigError(f"{fmu}: {var.name} (the {port} port) is {var.type}, it must be "
                              "an Integer")
        return PortVar(port, var.name, int(var.valueReference), str(var.type), causality)
    if var.type not in _REALS:
        raise ConfigError(f"{fmu}: {var.name} (the {port} port) is {var.type}, it must be a "
                          "Real (Float64)")
    factor, offset, note = _conversion(fmu, port, var, units)
    if note:
        notes.append(note)
    if causality == "input" and (factor != 1.0 or offset != 0.0):
        factor, offset = 1.0 / factor, -offset / factor  # SI -> the FMU's unit
    return PortVar(port, var.name, int(var.valueReference), "real", causality, factor, offset)


def _say_missing(ports: dict[str, PortVar], notes: list[str]) -> None:
    for axis in ("az", "el"):
        if f"theta_{axis}" not in ports:
            src = (f"q_{axis} + hull" if f"q_{axis}" in ports
                   else f"the encoder q_{axis}_enc + hull")
            notes.append(f"theta_{axis}: the FMU has no true angle; the metrics use {src}")
        if f"tau_{axis}_applied" not in ports:
            notes.append(f"tau_{axis}_applied: none; recorded as the command")
    hull_in = [p for p in HULL_PORTS if p in ports and ports[p].causality == "input"]
    if hull_in:
        notes.append(f"hull inputs {', '.join(hull_in)}: fed the scenario's hull motion at the "
                     "start of each step")
