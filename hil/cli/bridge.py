"""Command-line roles of the bridge: ``hil loop``, ``hil run``, ``hil dsp``."""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
from pathlib import Path
from typing import Any

from hil.errors import ConfigError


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
    g.add_argument("--quiet", action="store_true",
                   help="no live status (default: redrawn in place on a terminal, a plain "
                        "line per 10 %% of the run otherwise)")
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
                        "through ctypes on in-process buses, else as stabilizer-dsp on "
                        "SocketCAN (default: python)")


def _preset(args: argparse.Namespace) -> Any:
    from hil.cli.common import preset_from_args

    preset = preset_from_args(args)
    if getattr(args, "watchdog_ms", None) is not None:
        if not (math.isfinite(args.watchdog_ms) and args.watchdog_ms > 0):
            raise ConfigError(f"--watchdog-ms must be > 0, got {args.watchdog_ms:g}")
        preset = dataclasses.replace(
            preset, bridge=dataclasses.replace(preset.bridge, watchdog_ms=args.watchdog_ms))
    period_ms = 1e3 / preset.rate_hz
    if preset.bridge.watchdog_ms < 2 * period_ms:
        raise ConfigError(
            f"{preset.path}: bridge.watchdog_ms = {preset.bridge.watchdog_ms:g} ms is less than "
            f"2 ticks at {preset.rate_hz:g} Hz ({2 * period_ms:g} ms): it would trip between "
            f"commands; give --watchdog-ms"
        )
    return preset


def _check_plant_options(args: argparse.Namespace) -> None:
    """The plant side's own flags (hil loop, hil run)."""
    from hil.record.recorder import check_traffic_name
    from hil.record.signals_file import check_signals_name

    if not (math.isfinite(args.wait_dsp_s) and args.wait_dsp_s > 0):
        raise ConfigError(f"--wait-dsp-s must be a number of seconds > 0, got "
                          f"{args.wait_dsp_s:g}")
    if not (math.isfinite(args.spin_ms) and args.spin_ms >= 0):
        raise ConfigError(f"--spin-ms must be >= 0, got {args.spin_ms:g}")
    check_traffic_name(args.traffic)
    check_signals_name(args.signals)


def _check_dsp_options(args: argparse.Namespace) -> None:
    """The software DSP's own flags (hil loop, hil dsp)."""
    after = getattr(args, "reenable_after_ms", None)
    if after is not None and not (math.isfinite(after) and after >= 0):
        raise ConfigError(f"--reenable-after-ms must be a number of ms >= 0, got {after:g}")
    idle = getattr(args, "idle_timeout_s", None)
    if idle is not None and not (math.isfinite(idle) and idle > 0):
        raise ConfigError(f"--idle-timeout-s must be a number of seconds > 0, got {idle:g}")


def _common(args: argparse.Namespace) -> tuple[Any, Any, Any, Any]:
    from hil.cli.common import check_ticks, scenario_spec
    from hil.config import scenarios
    from hil.config.bus_profile import load_bus_profile
    from hil.config.faults import parse_faults

    if args.controller != "dsp":  # hil loop, hil dsp: the software DSP's controller
        from hil.cli.common import check_controller

        impl_c = getattr(args, "dsp_impl", "python") == "c"
        flag = "--dsp-impl c" if hasattr(args, "dsp_cpu") else "--impl c"
        check_controller(args, c_port_flag=flag if impl_c else None)
    preset = _preset(args)
    if hasattr(args, "wait_dsp_s"):  # the plant side: hil loop, hil run
        _check_plant_options(args)
    scenario = scenarios.build(scenario_spec(args), preset.dt_s)
    if hasattr(args, "wait_dsp_s"):
        check_ticks(scenario.duration_s, preset.rate_hz)
    _check_dsp_options(args)
    profile = load_bus_profile(args.bus)
    faults = parse_faults(args.faults)
    if hasattr(args, "dsp_cpu"):  # hil loop
        if args.dsp_cpu is not None and profile.host_dsp != "process":
            raise ConfigError(f"--dsp-cpu: on bus {profile.describe()} the software DSP runs "
                              "in the plant's own thread (host_dsp: inline); use --cpu")
        if args.cpu is not None and args.dsp_cpu is None and profile.host_dsp == "process":
            raise ConfigError(f"--cpu {args.cpu} on bus {profile.describe()} needs --dsp-cpu "
                              "too: the DSP process would inherit CPU "
                              f"{args.cpu} and share it with the plant")
    from hil.loop import rt

    rt.apply(args.rt_priority, args.lock_memory, args.cpu)
    return preset, scenario, profile, faults


def _live(args: argparse.Namespace) -> Any:
    """The live status (hil.live): None with --quiet."""
    from hil.live.status import console_status

    return console_status(args.quiet)


def _plant_hook(status: Any, scenario: Any) -> Any:
    if status is None:
        return None
    from hil.live.status import plant_hook

    return plant_hook(status, scenario.duration_s, tuple(scenario.window_s))


def _out(args: argparse.Namespace, command: str, preset: Any, scenario: Any) -> Path:
    from hil.cli.common import prepare_out

    return prepare_out(args, command, scenario.spec.label, duration_s=scenario.duration_s,
                       rate_hz=preset.rate_hz, traffic=True)


def cmd_loop(args: argparse.Namespace) -> int:
    from hil.cli.common import print_summary
    from hil.run import bridge

    preset, scenario, profile, faults = _common(args)
    if args.dsp_impl == "c" and profile.host_dsp == "process":
        from hil.dspkit.process import check_bus

        check_bus(profile)
    out = _out(args, "loop", preset, scenario)
    status = _live(args)
    try:
        summary = bridge.run_loop(
            preset, scenario, profile, args.controller, out, mode=args.mode, faults=faults,
            traffic_name=args.traffic, signals_name=args.signals, wait_dsp_s=args.wait_dsp_s,
            reenable_after_ms=args.reenable_after_ms, spin_s=args.spin_ms / 1e3,
            seed=args.seed, status_line=_plant_hook(status, scenario), dsp_cpu=args.dsp_cpu,
            dsp_impl=args.dsp_impl, dsp_rt=(args.rt_priority, args.lock_memory),
        )
    finally:
        if status is not None:
            status.close()
    print_summary(summary, out)
    return int(summary["exit_code"])


def cmd_run(args: argparse.Namespace) -> int:
    from hil.bus.open import open_bus
    from hil.cli.common import print_summary
    from hil.run import bridge

    args.controller = "dsp"
    preset, scenario, profile, faults = _common(args)
    out = _out(args, "run", preset, scenario)
    bus = open_bus(profile)
    status = _live(args)
    try:
        summary = bridge.run_plant(
            preset, scenario, bus, out, mode=args.mode, faults=faults,
            wait_dsp_s=args.wait_dsp_s, spin_s=args.spin_ms / 1e3, seed=args.seed,
            traffic_name=args.traffic, traffic_channel=profile.channel,
            signals_name=args.signals,
            status_line=_plant_hook(status, scenario),
            labels={"controller": "external DSP", "bus": profile.describe(),
                    "faults": faults.as_dict()},
        )
    finally:
        bus.shutdown()
        if status is not None:
            status.close()
    print_summary(summary, out)
    return int(summary["exit_code"])


def cmd_dsp(args: argparse.Namespace) -> int:
    from hil.run.dsp import dsp_outcome, run_dsp

    preset, scenario, profile, faults = _common(args)
    if args.dsp_impl == "c":
        from hil.dspkit import process
        from hil.run.factory import nominal_model

        return process.exec_c_dsp(process.c_dsp_argv(
            profile, preset, scenario.reference, args.controller, nominal_model, faults=faults,
            reenable_after_ms=args.reenable_after_ms, idle_timeout_s=args.idle_timeout_s))
    status = _live(args)
    hook = None
    if status is not None:
        from hil.live.status import dsp_hook

        hook = dsp_hook(status, scenario.duration_s)
    try:
        how, dsp = run_dsp(preset, scenario, profile, args.controller, faults=faults,
                           reenable_after_ms=args.reenable_after_ms,
                           idle_timeout_s=args.idle_timeout_s, busy_poll=args.busy_poll,
                           status_line=hook)
    finally:
        if status is not None:
            status.close()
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
    add_dsp_options(p, child=True)
    p.set_defaults(func=cmd_loop)

    p = sub.add_parser(
        "run", help="the plant side only, against the bench DSP (e.g. --bus can0)",
        description="Run the plant model in real time against the DSP on the bus: it sends "
                    "PLANT_Angles/PLANT_Rates every tick and applies DSP_TorqueCmd.")
    add_run_options(p, controller=False)
    add_bridge_options(p, "can0")
    add_plant_options(p)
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
