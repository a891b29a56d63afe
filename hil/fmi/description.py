"""modelDescription.xml of an exported FMU, FMI 2.0 co-simulation, from the variable table.

Outputs do not depend on the inputs within a step (the torque demand acts through the
plant's lag and RK4 over the next tick), so ModelStructure gives them no dependencies: an
importer may set the torques and step without an algebraic loop.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

from hil.fmi.model import ExportModel
from hil.fmi.variables import UNITS, Variable

__all__ = ["MODEL_IDENTIFIER", "SOURCE_FILES", "model_description_fmi2"]

MODEL_IDENTIFIER = "stabilizer_plant"
#: the compilation units of sources/ (the others are included by them)
SOURCE_FILES = ("fmi2_plant.c",)
BASE_UNITS = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")


def _fmt(value: float | int | bool | str) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        if not math.isfinite(value):
            raise ValueError(f"no XML literal for {value!r}")
        return repr(value)  # round-trips to the same double
    return str(value)


def model_description_fmi2(model: ExportModel, variables: list[Variable], guid: str,
                           generated: str) -> bytes:
    """The modelDescription.xml (FMI 2.0, co-simulation) of ``model``; ``generated`` is the
    generationDateAndTime (ISO 8601, UTC)."""
    root = ET.Element("fmiModelDescription", {
        "fmiVersion": "2.0",
        "modelName": "stabilizer_plant",
        "guid": guid,
        "description": f"stabilizer-hil gun stabilizer plant (turret azimuth + gun elevation): "
                       f"{model.label}; values fixed at export (docs/fmi.md)",
        "generationTool": "stabilizer-hil hil fmu-export",
        "generationDateAndTime": generated,
        "variableNamingConvention": "structured",
        "numberOfEventIndicators": "0",
    })
    cs = ET.SubElement(root, "CoSimulation", {
        "modelIdentifier": MODEL_IDENTIFIER,
        "needsExecutionTool": "false",
        "canHandleVariableCommunicationStepSize": "true",
        "canInterpolateInputs": "false",
        "maxOutputDerivativeOrder": "0",
        "canRunAsynchronuously": "false",
        "canBeInstantiatedOnlyOncePerProcess": "false",
        "canNotUseMemoryManagementFunctions": "false",
        "canGetAndSetFMUstate": "false",
        "canSerializeFMUstate": "false",
        "providesDirectionalDerivative": "false",
    })
    files = ET.SubElement(cs, "SourceFiles")
    for name in SOURCE_FILES:
        ET.SubElement(files, "File", {"name": name})

    used = sorted({v.unit for v in variables if v.unit is not None})
    units = ET.SubElement(root, "UnitDefinitions")
    for name in used:
        exps, factor = UNITS[name]
        u = ET.SubElement(units, "Unit", {"name": name})
        attrs = {k: str(exps[k]) for k in BASE_UNITS if k in exps}
        if factor != 1.0:
            attrs["factor"] = repr(factor)
        ET.SubElement(u, "BaseUnit", attrs)

    ET.SubElement(root, "DefaultExperiment", {
        "startTime": "0.0",
        "stopTime": _fmt(model.hull.duration_s if model.hull is not None else 10.0),
        "stepSize": _fmt(model.dt_s),
    })

    mv = ET.SubElement(root, "ModelVariables")
    for v in variables:
        attrs = {"name": v.name, "valueReference": str(v.vr), "description": v.description,
                 "causality": v.causality, "variability": v.variability}
        sv = ET.SubElement(mv, "ScalarVariable", attrs)
        t = {}
        if v.unit is not None:
            t["unit"] = v.unit
        if v.start is not None:
            t["start"] = _fmt(v.start)
        ET.SubElement(sv, v.kind, t)

    ms = ET.SubElement(root, "ModelStructure")
    outs = ET.SubElement(ms, "Outputs")
    init = ET.SubElement(ms, "InitialUnknowns")
    for i, v in enumerate(variables, start=1):
        if v.causality == "output":
            ET.SubElement(outs, "Unknown", {"index": str(i), "dependencies": ""})
            ET.SubElement(init, "Unknown", {"index": str(i), "dependencies": ""})
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True) + b"\n"
