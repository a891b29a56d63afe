"""``--plant-fmu FILE.fmu`` and ``--plant-map MAP.yaml`` of hil sim, hil loop and hil run:
any FMI 2.0 / 3.0 co-simulation FMU as the plant (hil.fmi.plant_fmu, docs/fmi.md), checked
before the run directory is made (hil.api.compose.plant_fmu_from_args), every refusal one
line."""

from __future__ import annotations

import argparse

__all__ = ["add_plant_fmu_options"]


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
