"""Command-line roles of the bridge: ``hil loop``, ``hil run``, ``hil dsp``."""

from __future__ import annotations

import argparse
import sys
from typing import Any


def add_bridge_options(p: argparse.ArgumentParser, default_bus: str) -> None:
    g = p.add_argument_group("bridge")
    g.add_argument("--bus", default=default_bus,
                   help=f"bus profile in configs/buses/ or a YAML path (default: {default_bus}; "
                        "virtual = in-process, udp = udp_multicast across processes, "
                        "vcan0 / can0 = SocketCAN)")
    g.add_argument("--watchdog-ms", type=float, default=None,
                   help="safe state after this long without a valid command (default: the "
                        "preset's bridge.watchdog_ms, 5 ms); must cover at least 2 ticks")
    g.add_argument("--cpu", type=int, default=None, metavar="N",
                   help="pin this process to CPU N (default: not pinned; with plant and DSP "
                        "in two processes, give them different CPUs)")
    g.add_argument("--rt-priority", type=int, default=None, metavar="N",
                   help="run the loop thread SCHED_FIFO at priority N (1-99; ros2_control uses "
                        "50; default: an ordinary task). RT throttling: the kernel keeps "
                        "1 - sched_rt_runtime_us / sched_rt_period_us of each second (default "
                        "50 ms) for ordinary tasks, so a FIFO loop that busy-waits its whole "
                        "period (--spin-ms >= the period, as at 1 kHz by default) can be "
                        "stopped for up to 50 ms once a second; sched_rt_runtime_us = -1 turns "
                        "that off (then put the loop on an isolated CPU). hil doctor shows both")
    g.add_argument("--lock-memory", action="store_true",
                   help="mlockall the process's current and future pages (no page faults or "
                        "swapping during the run); needs RLIMIT_MEMLOCK (ulimit -l) above what "
                        "the process maps, best unlimited, or root")
    g.add_argument("--faults", default=None, metavar="SPEC",
                   help="fault injection (or a YAML file of the same keys), e.g. drop=0.01 or "
                        "drop=0.001,delay=0.01,delay_ticks=1-5,duplicate=0.001,corrupt=0.001,"
                        "seed=7,dsp_stall_at_s=4,dsp_kill_at_s=8 (see hil/bus/faults.py)")


def add_plant_options(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("plant loop")
    g.add_argument("--mode", choices=("realtime", "lockstep"), default="realtime",
                   help="realtime: ticks on absolute deadlines; lockstep: wait for the command "
                        "answering each tick (deterministic, as fast as the loop allows)")
    g.add_argument("--spin-ms", type=float, default=2.0,
                   help="realtime: busy-wait this last part of each period instead of "
                        "sleeping (sleeps overshoot by up to 5 ms here); lockstep: poll this "
                        "long for each command before blocking (default: 2.0)")
    g.add_argument("--wait-dsp-s", type=float, default=10.0,
                   help="how long to wait for the DSP to be heard before tick 0 (default: 10; "
                        "a DSP in its own process can take longer to start)")
    g.add_argument("--start-safe", action="store_true",
                   help="start in the safe state (zero torque) and leave it only by the "
                        "DSP's re-enable handshake, REENABLE_REQUEST then ENABLE "
                        "(docs/dsp-kit.md): for a run after one that ended in a safe state. "
                        "A run never re-enabled ends fault (exit 1; default: start running)")
    g.add_argument("--quiet", action="store_true",
                   help="no live status (default: redrawn in place on a terminal, a plain "
                        "line per 10 %% of the run otherwise)")
    from hil.cli.plant_fmu import add_plant_fmu_options

    add_plant_fmu_options(p)
    g.add_argument("--traffic", default="traffic.log", metavar="NAME",
                   help="file name of the frame recording in the run directory; python-can "
                        "picks the format by suffix: .log (candump -L, default), .asc, .blf, "
                        ".csv, .mf4 (with the mdf extra)")


def add_dsp_options(p: argparse.ArgumentParser, child: bool = False) -> None:
    g = p.add_argument_group("software DSP")
    if child:
        g.add_argument("--dsp-cpu", type=int, default=None, metavar="M",
                       help="on a bus whose DSP runs as a second process (udp): pin that "
                            "process to CPU M (default: not pinned)")
    g.add_argument("--reenable-after-ms", type=float, default=None,
                   help="after the plant enters safe state, re-enable it after this long "
                        "(default: never: a person decides)")
    g.add_argument("--dsp-impl" if child else "--impl", dest="dsp_impl", default="python",
                   choices=("python", "c"),
                   help="python: hil.loop.dsp_side; c: the DSP kit's C (docs/dsp-kit.md), "
                        "through cffi on in-process buses, else as stabilizer-dsp on "
                        "SocketCAN (default: python)")


def add_scope_options(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("scope")
    g.add_argument("--scope", action="store_true",
                   help="start `hil scope` on the run directory beside the run (its own "
                        "process: it costs the loop nothing but CPU) and print its address "
                        "before tick 0; on a terminal it goes on serving the finished run "
                        "until Ctrl-C, otherwise it ends with the run (docs/scope.md; needs "
                        "the scope extra)")
    g.add_argument("--scope-port", type=int, default=5006, metavar="N",
                   help="the scope's TCP port (default 5006; 0: any free port)")
    g.add_argument("--scope-host", default="127.0.0.1", metavar="ADDR",
                   help="the scope's address (default 127.0.0.1; 0.0.0.0 serves other "
                        "machines, e.g. the engineer's desk)")


def _plant_command(args: argparse.Namespace, run: Any) -> int:
    """hil loop / hil run: ``run(args, live=, on_out=)`` under the live status, the summary
    printed, and the scope beside it with ``--scope``."""
    from hil.cli.common import print_summary
    from hil.live.status import console

    scope = None
    if args.scope:
        from hil.record.signals_file import require_module

        require_module("bokeh", "scope", "--scope")
        from hil.scope.launch import ScopeBeside

        scope = ScopeBeside(args.scope_port, args.scope_host)
    try:
        with console(args.quiet) as status:
            summary, out = run(args, live=status, on_out=scope.start if scope else None)
        print_summary(summary, out)
        if scope is not None:
            scope.linger(sys.stdout.isatty())
    finally:
        if scope is not None:
            scope.stop()
    return int(summary["exit_code"])


def cmd_loop(args: argparse.Namespace) -> int:
    from hil.api import compose

    return _plant_command(args, compose.loop)


def cmd_run(args: argparse.Namespace) -> int:
    from hil.api import compose

    return _plant_command(args, compose.plant)


def cmd_dsp(args: argparse.Namespace) -> int:
    from hil.api.compose import prepare_bridge
    from hil.run.dsp import dsp_outcome, run_dsp

    p = prepare_bridge(args)
    preset, scenario, profile, faults = p.preset, p.scenario, p.profile, p.faults
    if args.dsp_impl == "c":
        from hil.dspkit import process
        from hil.run.factory import nominal_model

        return process.exec_c_dsp(process.c_dsp_argv(
            profile, preset, scenario.reference, args.controller, nominal_model, faults=faults,
            reenable_after_ms=args.reenable_after_ms, idle_timeout_s=args.idle_timeout_s))
    from hil.live.status import console, dsp_hook

    with console(args.quiet) as status:
        how, dsp = run_dsp(preset, scenario, profile, args.controller, faults=faults,
                           reenable_after_ms=args.reenable_after_ms,
                           idle_timeout_s=args.idle_timeout_s, busy_poll=args.busy_poll,
                           status_line=None if status is None
                           else dsp_hook(status, scenario.duration_s))
    line, code = dsp_outcome(how, dsp)
    print(line, file=sys.stderr)
    return code


def register(sub: argparse._SubParsersAction) -> None:
    from hil.cli.common import add_run_options

    p = sub.add_parser(
        "loop", help="plant + software DSP over a bus (default: in-process virtual bus)",
        description="The vcan loopback: the plant and the software controller exchange CAN "
                    "frames over one bus. With no options: the paper's step test with SMC-RBF "
                    "on the in-process virtual bus (no vcan, no hardware needed).")
    add_run_options(p)
    add_bridge_options(p, "virtual")
    add_plant_options(p)
    add_scope_options(p)
    add_dsp_options(p, child=True)
    p.set_defaults(func=cmd_loop)

    p = sub.add_parser(
        "run", help="the plant side only, against the bench DSP (e.g. --bus can0)",
        description="Run the plant model in real time against the DSP on the bus: it sends "
                    "PLANT_Angles/PLANT_Rates every tick and applies DSP_TorqueCmd.")
    add_run_options(p, controller=False)
    add_bridge_options(p, "can0")
    add_plant_options(p)
    add_scope_options(p)
    p.set_defaults(func=cmd_run)

    p = sub.add_parser(
        "dsp", help="the software controller only, speaking the DSP's side of the protocol",
        description="Stand in for the bench DSP: answer each measurement pair with a torque "
                    "command, send the DSP heartbeat. Runs until the plant says it is done, "
                    "SIGINT/SIGTERM, or --idle-timeout-s without measurements.")
    add_run_options(p, out=False)  # the DSP records nothing: the plant side does
    add_bridge_options(p, "udp")
    add_dsp_options(p)
    p.add_argument("--idle-timeout-s", type=float, default=None,
                   help="exit (code 1) after this long without measurements (default: never)")
    p.add_argument("--quiet", action="store_true",
                   help="no live status (default: redrawn in place on a terminal, a plain "
                        "line per 10 %% of the run otherwise)")
    p.add_argument("--busy-poll", action="store_true",
                   help="while measurements flow, poll the bus without blocking instead of "
                        "a 10 ms blocking receive: for a machine with a core to spare for "
                        "it; on a 2-core VM it was worse (docs/socketcan.md; default: off)")
    p.set_defaults(func=cmd_dsp)
