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
    out = prepare_out(args, "sim", spec.label, duration_s=scenario.duration_s,
                      rate_hz=preset.rate_hz, traffic=False)
    from hil.live.status import console_status, sim_hook

    status = console_status(args.quiet)
    try:
        result = sim.run_offline(
            preset, scenario, args.controller, out, quantize_wire=args.quantize_wire,
            seed=args.seed, keep_signals=False, signals_name=args.signals,
            status_line=None if status is None else sim_hook(status, preset.dt_s,
                                                              tuple(scenario.window_s)),
        )
    finally:
        if status is not None:
            status.close()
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
    p.add_argument(
        "--quantize-wire",
        action="store_true",
        help="round measurements and commands exactly as the CAN frames do "
        "(equals a lock-step run over a bus)",
    )
    p.add_argument(
        "--quiet",
        action="store_true",
        help="no live status (default: a bar of ticks redrawn in place on a terminal, a "
        "plain line per 10 %% of the run otherwise)",
    )
    p.set_defaults(func=cmd_sim)
