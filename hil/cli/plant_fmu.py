"""``--plant-fmu FILE.fmu`` and ``--plant-map MAP.yaml`` of hil sim, hil loop and hil run:
any FMI 2.0 / 3.0 co-simulation FMU as the plant (hil.fmi.plant_fmu, docs/fmi.md), checked
before the run directory is made, every refusal one line."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from hil.errors import ConfigError

__all__ = ["add_plant_fmu_options", "plant_fmu_from_args"]


def add_plant_fmu_options(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("plant FMU")
    g.add_argument("--plant-fmu", metavar="FILE.fmu", default=None,
                   help="the plant is this FMI 2.0 / 3.0 co-simulation FMU, stepped at the "
                        "preset's tick through FMPy (fmi extra), instead of the built-in "
                        "plant: inputs tau_az_cmd, tau_el_cmd; outputs q_az_enc, q_el_enc, "
                        "omega_az_gyro, omega_el_gyro, theta_az, theta_el if it has them "
                        "(docs/fmi.md)")
    g.add_argument("--plant-map", metavar="MAP.yaml", default=None,
                   help="with --plant-fmu: port: FMU variable name, where its names differ "
                        "(null: it has no such port)")


def plant_fmu_from_args(args: argparse.Namespace, preset: Any, scenario: Any) -> Any:
    """The checked FMU of ``--plant-fmu`` (hil.fmi.plant_fmu.FmuSource), None without it."""
    fmu = getattr(args, "plant_fmu", None)
    map_path = getattr(args, "plant_map", None)
    if fmu is None:
        if map_path is not None:
            raise ConfigError("--plant-map is for --plant-fmu (it maps an FMU's variables to "
                              "the plant's ports)")
        return None
    if getattr(args, "mismatch", None) is not None:
        raise ConfigError("--mismatch scales the built-in plant; with --plant-fmu it would be "
                          "ignored (export the FMU with it: hil fmu-export --mismatch)")
    from hil.fmi.plant_fmu import load_plant_fmu

    return load_plant_fmu(Path(fmu), Path(map_path) if map_path else None, preset.dt_s,
                          scenario.excitation)
