"""``hil fmu-export``: the plant as an FMI co-simulation FMU (hil.fmi, docs/fmi.md)."""

from __future__ import annotations

import argparse
from pathlib import Path

from hil.cli.common import add_run_options, preset_from_args, scenario_spec


def cmd_fmu_export(args: argparse.Namespace) -> int:
    from hil.config import scenarios
    from hil.fmi.export import check_hull_length, write_fmu
    from hil.fmi.model import export_model

    preset = preset_from_args(args)
    spec = scenario_spec(args)
    samples = scenarios.kind(spec.name).hull_samples(spec, preset.dt_s)
    if samples is not None:  # before a long road is synthesised
        check_hull_length(samples)
    model = export_model(preset, scenarios.build(spec, preset.dt_s))
    done = write_fmu(model, Path(args.out), fmi_version=args.fmi_version)
    hull = (f"hull table of {done.hull_samples} samples" if done.hull_samples
            else "still hull")
    print(f"fmu-export: {done.path} (FMI {args.fmi_version}.0 co-simulation, "
          f"{done.n_variables} variables, step {preset.dt_s:g} s, {hull}; {model.label})")
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "fmu-export", help="write the plant as an FMI 2.0 or 3.0 co-simulation FMU (docs/fmi.md)",
        description="Write the preset's plant (its mismatch applied) as a co-simulation FMU: "
                    "the C plant that is bit-exact with hil sim's, its sources and a linux64 "
                    "binary; no Python needed to run it. Inputs tau_az_cmd, tau_el_cmd (N.m); "
                    "outputs q_az_enc, q_el_enc (rad), omega_az_gyro, omega_el_gyro (rad/s), "
                    "theta_az, theta_el (rad), the hull motion applied. Everything is fixed at "
                    "export: the preset, --mismatch, --rate-hz (the FMU's tick) and the hull "
                    "motion of --scenario (road: --road-class, --speed-kmh, --seed over "
                    "--duration-s, synthesised here and carried as a table; past its end the "
                    "hull holds its last sample; step: a still hull). The gyros are noise-free "
                    "(bias only). Needs FMPy's FMI headers (pip install -e '.[fmi]') and gcc.")
    p.add_argument("out", metavar="OUT.fmu", help="the FMU file to write (replaced if it exists)")
    p.add_argument("--fmi-version", default="2", choices=("2", "3"),
                   help="FMI version of the FMU (default 2)")
    add_run_options(p, controller=False, out=False)
    p.set_defaults(func=cmd_fmu_export)
