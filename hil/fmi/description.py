"""modelDescription.xml of an exported FMU (FMI 2.0 or 3.0 co-simulation) from the variable
table, and FMI 3's sources/buildDescription.xml.

Outputs do not depend on the inputs within a step (the torque demand acts through the
plant's lag and RK4 over the next tick), so ModelStructure gives them no dependencies: an
importer may set the torques and step without an algebraic loop.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

from hil.fmi.model import ExportModel
from hil.fmi.variables import UNITS, Variable

__all__ = ["BINARY_DIRS", "MODEL_IDENTIFIER", "SOURCE_FILES", "build_description_fmi3",
           "model_description_fmi2", "model_description_fmi3"]

MODEL_IDENTIFIER = "stabilizer_plant"
#: the compilation unit of sources/ per FMI version (it includes the others)
SOURCE_FILES = {"2": ("fmi2_plant.c",), "3": ("fmi3_plant.c",)}
#: where the linux64 binary goes per FMI version (FMI 3 names platforms by tuple)
BINARY_DIRS = {"2": "binaries/linux64", "3": "binaries/x86_64-linux"}
#: FMI 3 type of each of the table's kinds
FMI3_TYPES = {"Real": "Float64", "Integer": "Int64", "Boolean": "Boolean", "String": "String"}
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
    for name in SOURCE_FILES["2"]:
        ET.SubElement(files, "File", {"name": name})
    _units_and_experiment(root, model, variables)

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
    return _bytes(root)


def _bytes(root: ET.Element) -> bytes:
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True) + b"\n"


def _units_and_experiment(root: ET.Element, model: ExportModel,
                          variables: list[Variable]) -> None:
    """<UnitDefinitions> of every unit used, and <DefaultExperiment> (the same in 2 and 3)."""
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
        "stopTime": _fmt(model.duration_s),
        "stepSize": _fmt(model.dt_s),
    })


def model_description_fmi3(model: ExportModel, variables: list[Variable], token: str,
                           generated: str) -> bytes:
    """The modelDescription.xml (FMI 3.0, co-simulation) of ``model``: the same variables
    as FMI 2's, typed Float64 / Int64 / Boolean / String, after the independent variable
    ``time`` (value reference 0)."""
    root = ET.Element("fmiModelDescription", {
        "fmiVersion": "3.0",
        "modelName": "stabilizer_plant",
        "instantiationToken": token,
        "description": f"stabilizer-hil gun stabilizer plant (turret azimuth + gun elevation): "
                       f"{model.label}; values fixed at export (docs/fmi.md)",
        "generationTool": "stabilizer-hil hil fmu-export",
        "generationDateAndTime": generated,
        "variableNamingConvention": "structured",
    })
    ET.SubElement(root, "CoSimulation", {
        "modelIdentifier": MODEL_IDENTIFIER,
        "canHandleVariableCommunicationStepSize": "true",
        "fixedInternalStepSize": _fmt(model.dt_s),
        "hasEventMode": "false",
        "providesIntermediateUpdate": "false",
    })
    _units_and_experiment(root, model, variables)
    mv = ET.SubElement(root, "ModelVariables")
    ET.SubElement(mv, "Float64", {"name": "time", "valueReference": "0",
                                  "causality": "independent", "variability": "continuous",
                                  "unit": "s", "description": "simulation time"})
    for v in variables:
        attrs = {"name": v.name, "valueReference": str(v.vr), "description": v.description,
                 "causality": v.causality, "variability": v.variability}
        if v.unit is not None:
            attrs["unit"] = v.unit
        if v.start is not None and v.kind != "String":
            attrs["start"] = _fmt(v.start)
        el = ET.SubElement(mv, FMI3_TYPES[v.kind], attrs)
        if v.start is not None and v.kind == "String":
            ET.SubElement(el, "Start", {"value": str(v.start)})
    ms = ET.SubElement(root, "ModelStructure")
    outs = [v for v in variables if v.causality == "output"]
    for tag in ("Output", "InitialUnknown"):
        for v in outs:
            ET.SubElement(ms, tag, {"valueReference": str(v.vr), "dependencies": ""})
    return _bytes(root)


def build_description_fmi3() -> bytes:
    """sources/buildDescription.xml: the one file to compile, as C99 without contraction."""
    root = ET.Element("fmiBuildDescription", {"fmiVersion": "3.0"})
    cfg = ET.SubElement(root, "BuildConfiguration", {"modelIdentifier": MODEL_IDENTIFIER})
    files = ET.SubElement(cfg, "SourceFileSet", {"language": "C99",
                                                 "compilerOptions": "-ffp-contract=off"})
    for name in SOURCE_FILES["3"]:
        ET.SubElement(files, "SourceFile", {"name": name})
    return _bytes(root)
