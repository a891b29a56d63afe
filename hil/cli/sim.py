"""``hil sim``: the closed loop offline, no bus (hil.run.sim)."""

from __future__ import annotations

import argparse

from hil.cli.common import (
    add_run_options,
    check_controller,
    check_ticks,
    prepare_out,
    preset_from_args,
    print_summary,
    scenario_spec,
)
from hil.cli.plant_fmu import add_plant_fmu_options, plant_fmu_from_args


def cmd_sim(args: argparse.Namespace) -> int:
    from hil.config import scenarios
    from hil.record.signals_file import check_signals_name
    from hil.run import sim

    check_controller(args)
    preset = preset_from_args(args)
    spec = scenario_spec(args)
    check_signals_name(args.signals)
    scenario = scenarios.build(spec, preset.dt_s)
    check_ticks(scenario.duration_s, preset.rate_hz)
    plant_fmu = plant_fmu_from_args(args, preset, scenario)
    out = prepare_out(args, "sim", spec.label, duration_s=scenario.duration_s,
                      rate_hz=preset.rate_hz, traffic=False)
    result = sim.run_offline(
        preset, scenario, args.controller, out, quantize_wire=args.quantize_wire, seed=args.seed,
        keep_signals=False, signals_name=args.signals, dsp_impl=args.dsp_impl,
        plant_fmu=plant_fmu,
    )
    print_summary(result.summary, out)
    return int(result.summary["exit_code"])


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "sim",
        help="offline closed loop, no bus: writes summary.json, signals.csv",
        description="Run plant and software controller in one loop without any "
        "bus, as fast as possible.",
    )
    add_run_options(p)
    add_plant_fmu_options(p)
    p.add_argument(
        "--quantize-wire",
        action="store_true",
        help="round measurements and commands exactly as the CAN frames do "
        "(equals a lock-step run over a bus)",
    )
    p.add_argument(
        "--quiet",
        action="store_true",
        help="no live status line, as for hil loop and hil run (hil sim has none: taken so "
        "that one set of flags works for all three)",
    )
    p.add_argument(
        "--dsp-impl", choices=("python", "c"), default="python",
        help="the controller: the Python law (default) or its C port, the DSP kit's "
        "source compiled as double (needs a C compiler)",
    )
    p.set_defaults(func=cmd_sim)
