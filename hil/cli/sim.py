"""``hil sim``: the closed loop offline, no bus (hil.run.sim)."""

from __future__ import annotations

import argparse

from hil.cli.common import add_run_options, print_summary
from hil.cli.plant_fmu import add_plant_fmu_options


def cmd_sim(args: argparse.Namespace) -> int:
    from hil.api import compose
    from hil.live.status import console

    with console(args.quiet) as status:
        summary, out = compose.sim(args, live=status)
    print_summary(summary, out)
    return int(summary["exit_code"])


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
        help="no live status (default: a bar of ticks redrawn in place on a terminal, a "
        "plain line per 10 %% of the run otherwise)",
    )
    p.add_argument(
        "--dsp-impl", choices=("python", "c"), default="python",
        help="the controller: the Python law (default) or its C port, the DSP kit's "
        "source compiled as double (needs a C compiler)",
    )
    p.set_defaults(func=cmd_sim)
