"""``hil doctor [--bus PROFILE]``: what on this machine and bus will cost deadlines.

Reads /proc, /sys and ``ip -details -statistics -json link show`` (no root, changes
nothing), then runs hil bench's empty-loop floor for ``--floor-s``. Exit code 0 when no
check fails, 1 when one does, 2 for bad input. Two options are hidden from ``--help``:
``--root DIR`` reads DIR/proc and DIR/sys instead (the tests' fake trees, or a copy of
another machine's), ``--ip-json FILE`` takes ip's JSON from a file.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

from hil.errors import ConfigError


def cmd_doctor(args: argparse.Namespace) -> int:
    from hil.config.bus_profile import load_bus_profile
    from hil.doctor import can, report

    if not args.floor_s >= 0:
        raise ConfigError(f"--floor-s must be >= 0 (0 skips the floor), got {args.floor_s:g}")
    if not 1.0 <= args.rate_hz <= 20_000.0:
        raise ConfigError(f"--rate-hz must be in [1, 20000], got {args.rate_hz:g}")
    n_cpus = os.cpu_count() or 1
    if args.cpu is not None and not 0 <= args.cpu < n_cpus:
        raise ConfigError(f"--cpu {args.cpu}: this machine has CPUs 0-{n_cpus - 1}")
    root = Path(args.root)
    if not (root / "proc").is_dir():
        raise ConfigError(f"--root {root}: no proc directory there")
    profile = load_bus_profile(args.bus)
    ip = can.ip_from_file(Path(args.ip_json)) if args.ip_json else can.run_ip
    if args.floor_s > 0:
        print(f"hil doctor: reading /proc, /sys and ip, then {args.floor_s:g} s of empty loop "
              "...", file=sys.stderr)
    checks = report.diagnose(root, profile, cpu=args.cpu, floor_s=args.floor_s,
                             rate_hz=args.rate_hz, ip=ip)
    if args.json:
        print(json.dumps(report.as_json(checks, profile, root), indent=2))
    else:
        print(report.render(checks, profile))
    return report.exit_code(checks)


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "doctor", help="what on this machine and its CAN bus will cost realtime deadlines",
        description="Check the kernel (PREEMPT_RT, isolcpus, governor, idle states, RT "
                    "throttling, the rt-priority and memory-lock limits, swap) and the bus "
                    "profile's CAN interface (state, bitrate, sample point, restart-ms, error "
                    "counters, txqueuelen), then measure the machine's floor: an empty loop on "
                    "the loop's deadlines. Reads /proc, /sys and ip; needs no root and changes "
                    "nothing. Each line: ok / warn / fail and what to do. Exit code 0 when "
                    "nothing fails. Step by step: docs/bench-pc.md.")
    p.add_argument("--bus", default="can0",
                   help="bus profile whose interface to check (default: can0; vcan0 and the "
                        "in-process virtual / udp profiles have no bitrate to check)")
    p.add_argument("--cpu", type=int, default=None, metavar="N",
                   help="CPU the loop will run on: the floor runs there, and it should be an "
                        "isolated one (default: the last isolated CPU, or not pinned)")
    p.add_argument("--floor-s", type=float, default=5.0,
                   help="length of the empty-loop floor measurement (default: 5; 0 skips it)")
    p.add_argument("--rate-hz", type=float, default=1000.0,
                   help="loop rate of the floor measurement (default: 1000)")
    p.add_argument("--json", action="store_true", help="the checks as JSON, for scripts")
    p.add_argument("--root", default="/", help=argparse.SUPPRESS)
    p.add_argument("--ip-json", default=None, help=argparse.SUPPRESS)
    p.set_defaults(func=cmd_doctor)
