"""The ``hil`` command: offline simulation, the real-time bridge roles, reports, benchmarks.

Every error a user can cause (a bad preset, a missing file, a bus that cannot be opened)
is printed as one line ``hil: error: ...`` with exit code 2 (configuration) or 3 (bus);
a run that ends on a fault exits 1; SIGINT exits 130 after the recording is closed.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

from hil.errors import HilError

EPILOG = """\
examples:
  hil loop                                   paper step test, SMC-RBF, in-process virtual bus
  hil sim --preset bench --scenario step --controller pid --out runs/pid
  hil sim --scenario road --road-class E --speed-kmh 30 --out runs/e30
  hil sim --scenario replay --excitation configs/excitation/road_E_30kmh.csv
  hil dsp --bus udp   and, in another shell,   hil run --bus udp
presets are in configs/presets/, bus profiles in configs/buses/ (or give a path to a YAML).
"""


def add_run_options(p: argparse.ArgumentParser, *, controller: bool = True) -> None:
    """Options shared by every command that runs a scenario."""
    g = p.add_argument_group("scenario")
    g.add_argument(
        "--preset",
        default="bench",
        help="preset name in configs/presets/ or a YAML path (default: bench; "
        "paper-literal = the paper's numbers as printed)",
    )
    g.add_argument(
        "--scenario",
        default="step",
        choices=("step", "road", "replay"),
        help="step: Eq. 16 step command; road: hold 0 on an ISO 8608 road; "
        "replay: hold 0 under a measured hull-motion CSV (default: step)",
    )
    g.add_argument(
        "--road-class",
        default="D",
        metavar="A-H",
        help="ISO 8608 road class for --scenario road (default: D)",
    )
    g.add_argument(
        "--speed-kmh",
        type=float,
        default=20.0,
        help="vehicle speed for --scenario road (default: 20)",
    )
    g.add_argument(
        "--excitation",
        metavar="CSV",
        help="hull-motion file for --scenario replay (schema: docs/excitation.md)",
    )
    g.add_argument(
        "--excitation-scale",
        type=float,
        default=1.0,
        help="scale applied to the replayed hull motion (default: 1.0)",
    )
    g.add_argument(
        "--duration-s",
        type=float,
        default=None,
        help="run length (default: 10 s, or the replay file's length)",
    )
    g.add_argument(
        "--seed",
        type=int,
        default=0,
        help="seed of the road profile and the gyro noise (default: 0)",
    )
    if controller:
        g.add_argument(
            "--controller",
            default="smc_rbf",
            choices=("smc_rbf", "smc", "pid"),
            help="software controller (default: smc_rbf)",
        )
    p.add_argument(
        "--out",
        metavar="DIR",
        default=None,
        help="run directory to write (default: runs/<command>-<scenario>-<time>)",
    )


def default_out(command: str, label: str) -> Path:
    import time

    return Path("runs") / f"{command}-{label}-{time.strftime('%Y%m%d-%H%M%S')}"


def cmd_sim(args: argparse.Namespace) -> int:
    from hil.config import scenarios
    from hil.config.preset import load_preset
    from hil.run import sim

    preset = load_preset(args.preset)
    spec = scenarios.spec_from_args(args)
    scenario = scenarios.build(spec, preset.dt_s)
    out = Path(args.out) if args.out else default_out("sim", spec.label)
    result = sim.run_offline(
        preset, scenario, args.controller, out, quantize_wire=args.quantize_wire, seed=args.seed
    )
    print_summary(result.summary, out)
    return 0


def print_summary(summary: dict, out: Path) -> None:
    """A few readable lines about a finished run."""

    def fmt(v: object, unit: str = "", scale: float = 1.0) -> str:
        if v is None:
            return "n/a"
        return f"{float(v) * scale:.4g}{unit}"

    print(
        f"{summary.get('mode', 'run')}: preset={summary['preset']} scenario={summary['scenario']} "
        f"controller={summary['controller']} ended={summary['ended']}"
    )
    for axis in ("az", "el"):
        m = (summary.get("metrics") or {}).get(axis) or {}
        print(
            f"  {axis}: settling {fmt(m.get('settling_time_s'), ' s')}, overshoot "
            f"{fmt(m.get('overshoot'), ' %', 100)}, peak torque "
            f"{fmt(m.get('peak_torque_nm'), ' N*m')}, "
            f"mu_theta {fmt(m.get('mean_abs_error_rad'), ' mrad', 1e3)}"
        )
    loop = summary.get("loop")
    if loop:
        print(
            f"  loop: {loop.get('ticks')} ticks, overruns {loop.get('overruns')}, "
            f"jitter p99.9 {fmt(loop.get('tick_late_us', {}).get('p99.9'), ' us')}, "
            f"rtt p99 {fmt(loop.get('rtt_us', {}).get('p99'), ' us')}, "
            f"rejected {sum(loop.get('rejected', {}).values())}"
        )
    print(f"  written: {out}/summary.json, {out}/signals.csv")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="hil",
        description="Hardware-in-the-loop bridge for the gun stabilizer of an all-electric tank "
        "(turret azimuth + gun elevation): plant model over CAN against the bench "
        "DSP, or against a software SMC-RBF / SMC / PID controller.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")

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

    for register in _extra_commands():
        register(sub)
    return parser


def _extra_commands() -> list[Callable[[argparse._SubParsersAction], None]]:
    """Sub-commands living in their own modules (imported here, not at start-up cost)."""
    from hil.bench import suite
    from hil.campaign import reproduce
    from hil.cli import bridge, doctor
    from hil.record import report

    return [bridge.register, report.register, reproduce.register, suite.register, doctor.register]


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except HilError as exc:
        print(f"hil: error: {exc}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        print("hil: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
