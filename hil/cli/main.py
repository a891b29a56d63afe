"""The ``hil`` command: offline simulation, the real-time bridge roles, reports, benchmarks.

Every error a user can cause (a bad preset, a missing file, a bus that cannot be opened)
is printed as one line ``hil: error: ...`` with exit code 2 (configuration) or 3 (bus);
a run that ends on a fault exits 1; SIGINT exits 130 after the recording is closed.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence

from hil.cli.parser import HilParser, foreign_flags
from hil.controllers import ControllerError
from hil.errors import HilError

EPILOG = """\
examples:
  hil loop                                   paper step test, SMC-RBF, in-process virtual bus
  hil sim --preset bench --scenario step --controller pid --out runs/pid
  hil sim --scenario road --road-class E --speed-kmh 30 --out runs/e30
  hil sim --scenario replay --excitation configs/excitation/road_E_30kmh.csv
  hil sweep configs/sweeps/smoke.yaml        a campaign of cases, batched, on all cores
  hil dsp --bus udp   and, in another shell,   hil run --bus udp
presets are in configs/presets/, bus profiles in configs/buses/ (or give a path to a YAML).
"""


def build_parser() -> HilParser:
    parser = HilParser(
        prog="hil",
        description="Hardware-in-the-loop bridge for the gun stabilizer of an all-electric tank "
        "(turret azimuth + gun elevation): plant model over CAN against the bench "
        "DSP, or against a software SMC-RBF / SMC / PID controller.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")

    for register in _extra_commands():
        register(sub)
    parser.commands = sub.choices  # type: ignore[attr-defined]  # for foreign_flags
    return parser


def _extra_commands() -> list[Callable[[argparse._SubParsersAction], None]]:
    """The sub-commands, one module each (imported here, not at start-up cost)."""
    from hil.cli import (
        bench,
        bridge,
        doctor,
        dspkit,
        fmu,
        recover,
        report,
        reproduce,
        scope,
        sim,
        sweep,
    )

    return [sim.register, bridge.register, report.register, recover.register, reproduce.register,
            sweep.register, bench.register, dspkit.register, doctor.register, fmu.register,
            scope.register]


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args, extras = parser.parse_known_args(argv)
    if extras:  # one line naming the flag and the commands it is for, not the usage
        parser.error(foreign_flags(getattr(args, "command", None), extras,
                                   parser.commands))  # type: ignore[attr-defined]
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except HilError as exc:
        print(f"hil: error: {exc}", file=sys.stderr)
        return exc.exit_code
    except ControllerError as exc:  # hil sim: the controller failed (the bridge catches it)
        print(f"hil: error: controller failed: {exc}", file=sys.stderr)
        return 1
    except OSError as exc:  # a path the checks did not foresee: still one line
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"hil: error: {where}{exc.strerror or exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("hil: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
