"""``hil sim``: the closed loop offline, no bus (hil.run.sim)."""

from __future__ import annotations

import argparse
from pathlib import Path

from hil.cli.common import add_run_options, default_out, print_summary


def cmd_sim(args: argparse.Namespace) -> int:
    from hil.config import scenarios
    from hil.config.preset import load_preset, with_mismatch
    from hil.run import sim

    preset = with_mismatch(load_preset(args.preset), args.mismatch)
    spec = scenarios.spec_from_args(args)
    scenario = scenarios.build(spec, preset.dt_s)
    out = Path(args.out) if args.out else default_out("sim", spec.label)
    result = sim.run_offline(
        preset, scenario, args.controller, out, quantize_wire=args.quantize_wire, seed=args.seed
    )
    print_summary(result.summary, out)
    return 0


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
    p.set_defaults(func=cmd_sim)
