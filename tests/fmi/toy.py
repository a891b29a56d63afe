"""Purpose-built plant FMUs for the import tests: tests/fmi/c/toy_plant.c compiled with the
switches that make it misbehave, and a model description written here to the test's wish
(names, units, causalities, FMI version, interface), zipped as an FMU."""

from __future__ import annotations

import shutil
import subprocess
import zipfile
from dataclasses import dataclass, replace
from pathlib import Path
from xml.sax.saxutils import escape

import pytest

C_SOURCE = Path(__file__).resolve().parent / "c" / "toy_plant.c"
IDENT = "toy_plant"
GUID = "{8c4e810f-3df3-4a00-8276-176fa3c9f000}"


@dataclass(frozen=True)
class Var:
    name: str
    vr: int
    causality: str = "output"
    unit: str | None = "rad"
    kind: str = "Real"


#: the toy's value references (toy_plant.c) under the plant's own port names
PORTS = (
    Var("tau_az_cmd", 0, "input", "N.m"), Var("tau_el_cmd", 1, "input", "N.m"),
    Var("q_az_enc", 2), Var("q_el_enc", 3),
    Var("omega_az_gyro", 4, unit="rad/s"), Var("omega_el_gyro", 5, unit="rad/s"),
    Var("theta_az", 6), Var("theta_el", 7),
    Var("J", 11, "parameter", "kg.m2"),
)
HULL_INPUTS = (Var("hull_pitch", 8, "input"), Var("hull_pitch_rate", 9, "input", "rad/s"))
UNITS = {"rad": {"rad": 1}, "rad/s": {"rad": 1, "s": -1}, "N.m": {"kg": 1, "m": 2, "s": -2},
         "kg.m2": {"kg": 1, "m": 2}, "deg": {"rad": 1, "factor": 0.017453292519943295},
         "deg/s": {"rad": 1, "s": -1, "factor": 0.017453292519943295},
         "m": {"m": 1}}


def compiler() -> str:
    cc = shutil.which("gcc") or shutil.which("cc")
    if cc is None:  # pragma: no cover
        pytest.skip("no C compiler for the toy FMU")
    return cc


def renamed(vars_: tuple[Var, ...], names: dict[str, str]) -> tuple[Var, ...]:
    return tuple(replace(v, name=names.get(v.name, v.name)) for v in vars_)


def with_units(vars_: tuple[Var, ...], units: dict[str, str | None]) -> tuple[Var, ...]:
    return tuple(replace(v, unit=units[v.name]) if v.name in units else v for v in vars_)


def model_description(vars_: tuple[Var, ...], fmi_version: str, interface: str,
                      step_s: float) -> str:
    used = sorted({v.unit for v in vars_ if v.unit and v.unit in UNITS})
    units = "".join(
        f'<Unit name="{escape(u)}"><BaseUnit '
        + " ".join(f'{k}="{x}"' for k, x in UNITS[u].items()) + "/></Unit>" for u in used)
    sv = []
    for v in vars_:
        unit = f' unit="{escape(v.unit)}"' if v.unit and v.kind == "Real" else ""
        start = ' start="0"' if v.causality in ("input", "parameter") else ""
        var = ' variability="fixed"' if v.causality == "parameter" else ""
        sv.append(f'<ScalarVariable name="{escape(v.name)}" valueReference="{v.vr}" '
                  f'causality="{v.causality}"{var}><{v.kind}{unit}{start}/></ScalarVariable>')
    outputs = [i + 1 for i, v in enumerate(vars_) if v.causality == "output"]
    structure = ("<Outputs>" + "".join(f'<Unknown index="{i}"/>' for i in outputs)
                 + "</Outputs>") if outputs else ""
    iface = (f'<CoSimulation modelIdentifier="{IDENT}" '
             'canHandleVariableCommunicationStepSize="true"/>' if interface == "cs"
             else f'<ModelExchange modelIdentifier="{IDENT}"/>')
    return (f'<?xml version="1.0" encoding="UTF-8"?>\n<fmiModelDescription '
            f'fmiVersion="{fmi_version}" modelName="toy" guid="{GUID}" '
            f'variableNamingConvention="flat">{iface}'
            f"<UnitDefinitions>{units}</UnitDefinitions>"
            f'<DefaultExperiment stepSize="{step_s!r}"/>'
            f"<ModelVariables>{''.join(sv)}</ModelVariables>"
            f"<ModelStructure>{structure}</ModelStructure></fmiModelDescription>\n")


def build(where: Path, *, vars_: tuple[Var, ...] = PORTS, defines: dict[str, str] | None = None,
          fmi_version: str = "2.0", interface: str = "cs", binary_dir: str | None = "linux64",
          step_s: float = 1e-3, name: str = "toy") -> Path:
    """The toy FMU at ``where/name.fmu``."""
    where.mkdir(parents=True, exist_ok=True)
    fmu = where / f"{name}.fmu"
    with zipfile.ZipFile(fmu, "w") as zf:
        zf.writestr("modelDescription.xml",
                    model_description(vars_, fmi_version, interface, step_s))
        if binary_dir is not None:
            so = where / f"{name}.so"
            flags = [f"-D{k}={v}" for k, v in (defines or {}).items()]
            subprocess.run([compiler(), "-std=c99", "-O1", "-fPIC", "-shared",
                            "-fvisibility=hidden", *flags, "-o", str(so), str(C_SOURCE), "-lm"],
                           check=True)
            zf.write(so, f"binaries/{binary_dir}/{IDENT}.so")
    return fmu
