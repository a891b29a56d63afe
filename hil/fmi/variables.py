"""The exported FMU's variables: one table, read by the model description and the C header.

Inputs and outputs have fixed value references (1, 2, ...: :data:`PORTS`) and the names of
issue 23 (docs/fmi.md), the ones a plant FMU imported back is expected to have; the values
fixed at export follow them as constants (``causality="local" variability="constant"``:
shown by a tool, never settable, since the C runs on numbers derived from them at export).
"""

from __future__ import annotations

from dataclasses import dataclass

from hil.fmi.model import Constant, ExportModel

__all__ = ["PORTS", "UNITS", "Port", "Variable", "variables"]


@dataclass(frozen=True)
class Port:
    """An input or output of the FMU: ``c_name`` names its value reference in C,
    ``VR_<c_name>`` of the generated fmu_config.h, which hil/fmi/c/plant_fmu.h reads."""

    name: str
    kind: str  # Real | Integer
    causality: str  # input | output
    unit: str | None
    description: str
    c_name: str


PORTS: tuple[Port, ...] = (
    Port("tau_az_cmd", "Real", "input", "N.m",
         "azimuth joint torque demand (as DSP_TorqueCmd carries it), held over the step",
         "TAU_AZ_CMD"),
    Port("tau_el_cmd", "Real", "input", "N.m",
         "elevation joint torque demand (as DSP_TorqueCmd carries it), held over the step",
         "TAU_EL_CMD"),
    Port("q_az_enc", "Real", "output", "rad", "azimuth encoder (relative angle, quantised)",
         "Q_AZ_ENC"),
    Port("q_el_enc", "Real", "output", "rad", "elevation encoder (relative angle, quantised)",
         "Q_EL_ENC"),
    Port("omega_az_gyro", "Real", "output", "rad/s",
         "azimuth gyro: inertial rate plus bias (no noise)", "OMEGA_AZ_GYRO"),
    Port("omega_el_gyro", "Real", "output", "rad/s",
         "elevation gyro: inertial rate plus bias (no noise)", "OMEGA_EL_GYRO"),
    Port("theta_az", "Real", "output", "rad", "true inertial azimuth angle (hull yaw + q_az)",
         "THETA_AZ"),
    Port("theta_el", "Real", "output", "rad", "true inertial elevation angle (hull pitch + "
         "q_el)", "THETA_EL"),
    Port("q_az", "Real", "output", "rad", "true relative azimuth angle", "Q_AZ"),
    Port("q_el", "Real", "output", "rad", "true relative elevation angle", "Q_EL"),
    Port("tau_az_applied", "Real", "output", "N.m",
         "azimuth joint torque the actuator delivers (after limits and lag)", "TAU_AZ_APPLIED"),
    Port("tau_el_applied", "Real", "output", "N.m",
         "elevation joint torque the actuator delivers (after limits and lag)",
         "TAU_EL_APPLIED"),
    Port("hull_yaw", "Real", "output", "rad", "hull inertial yaw applied", "HULL_YAW"),
    Port("hull_yaw_rate", "Real", "output", "rad/s", "hull yaw rate applied", "HULL_YAW_RATE"),
    Port("hull_yaw_acc", "Real", "output", "rad/s2", "hull yaw acceleration applied",
         "HULL_YAW_ACC"),
    Port("hull_pitch", "Real", "output", "rad", "hull inertial pitch applied", "HULL_PITCH"),
    Port("hull_pitch_rate", "Real", "output", "rad/s", "hull pitch rate applied",
         "HULL_PITCH_RATE"),
    Port("hull_pitch_acc", "Real", "output", "rad/s2", "hull pitch acceleration applied",
         "HULL_PITCH_ACC"),
    Port("hull_accel_z", "Real", "output", "m/s2", "hull vertical acceleration applied",
         "HULL_ACCEL_Z"),
    Port("saturations_az", "Integer", "output", None,
         "ticks whose azimuth command hit a limit", "SATURATIONS_AZ"),
    Port("saturations_el", "Integer", "output", None,
         "ticks whose elevation command hit a limit", "SATURATIONS_EL"),
    Port("end_stop_hits", "Integer", "output", None,
         "times the elevation reached a hard stop", "END_STOP_HITS"),
)

#: every unit the FMU uses: name -> SI base-unit exponents (kg, m, s, A, K, mol, cd, rad),
#: and a factor where the unit is not coherent SI
UNITS: dict[str, tuple[dict[str, int], float]] = {
    "N.m": ({"kg": 1, "m": 2, "s": -2}, 1.0),
    "N.m.s/rad": ({"kg": 1, "m": 2, "s": -1, "rad": -1}, 1.0),
    "N.m/rad": ({"kg": 1, "m": 2, "s": -2, "rad": -1}, 1.0),
    "N": ({"kg": 1, "m": 1, "s": -2}, 1.0),
    "kg": ({"kg": 1}, 1.0),
    "kg.m2": ({"kg": 1, "m": 2}, 1.0),
    "m": ({"m": 1}, 1.0),
    "m/s2": ({"m": 1, "s": -2}, 1.0),
    "s": ({"s": 1}, 1.0),
    "rad": ({"rad": 1}, 1.0),
    "rad/s": ({"rad": 1, "s": -1}, 1.0),
    "rad/s2": ({"rad": 1, "s": -2}, 1.0),
    "km/h": ({"m": 1, "s": -1}, 1.0 / 3.6),
}


@dataclass(frozen=True)
class Variable:
    """One ScalarVariable: a port or a constant, with its value reference."""

    name: str
    vr: int
    kind: str  # Real | Integer | Boolean | String
    causality: str  # input | output | local
    variability: str  # continuous | discrete | constant
    unit: str | None
    description: str
    start: float | int | bool | str | None
    c_name: str | None = None


def _kind(value: float | int | bool | str) -> str:
    if isinstance(value, bool):
        return "Boolean"
    if isinstance(value, int):
        return "Integer"
    if isinstance(value, float):
        return "Real"
    return "String"


def variables(model: ExportModel) -> list[Variable]:
    """The ports (value references 1..len(PORTS)) then ``model``'s constants."""
    out: list[Variable] = []
    for vr, p in enumerate(PORTS, start=1):
        variability = "continuous" if p.kind == "Real" else "discrete"
        start = 0.0 if p.causality == "input" else None
        out.append(Variable(p.name, vr, p.kind, p.causality, variability, p.unit,
                            p.description, start, p.c_name))
    for vr, c in enumerate(model.constants, start=len(PORTS) + 1):
        out.append(_constant(c, vr))
    return out


def _constant(c: Constant, vr: int) -> Variable:
    kind = _kind(c.value)
    return Variable(c.name, vr, kind, "local", "constant", c.unit if kind == "Real" else None,
                    c.description, c.value)
