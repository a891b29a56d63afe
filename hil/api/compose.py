"""What ``hil sim``, ``hil loop`` and ``hil run`` do beyond parsing and printing: check the
options, build the preset, scenario, bus profile and faults, make the run directory and
run (hil.run.sim, hil.run.bridge). The CLI and :class:`hil.api.Bench` both call these, so a
run through either writes the same summary.json (tests/api/test_api_cli.py).

The options come as an ``argparse.Namespace`` (the CLI's, or :func:`hil.api.options.namespace`).
``status_line`` is the caller's: the CLI prints one, the API none.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import can

from hil.api.options import (
    check_controller,
    check_ticks,
    prepare_out,
    preset_from_args,
    scenario_spec,
)
from hil.config.bus_profile import BusProfile
from hil.config.faults import FaultSpec
from hil.config.preset import Preset
from hil.config.scenarios import Scenario
from hil.errors import ConfigError
from hil.run.start_safe import StartSafe

StatusLine = Callable[[Any], None] | None
OnOut = Callable[[Path], None] | None  # told the run directory before the run starts


@dataclasses.dataclass(frozen=True)
class Prepared:
    """A bridge run's inputs, checked: what :func:`prepare_bridge` returns."""

    preset: Preset
    scenario: Scenario
    profile: BusProfile
    faults: FaultSpec


def plant_fmu_from_args(args: argparse.Namespace, preset: Any, scenario: Any) -> Any:
    """The checked FMU of ``--plant-fmu`` (hil.fmi.plant_fmu.FmuSource), None without it."""
    fmu = getattr(args, "plant_fmu", None)
    map_path = getattr(args, "plant_map", None)
    if fmu is None:
        if map_path is not None:
            raise ConfigError("--plant-map is for --plant-fmu (it maps an FMU's variables to "
                              "the plant's ports)")
        return None
    if getattr(args, "mismatch", None) is not None:
        raise ConfigError("--mismatch scales the built-in plant; with --plant-fmu it would be "
                          "ignored (export the FMU with it: hil fmu-export --mismatch)")
    from hil.fmi.plant_fmu import load_plant_fmu

    return load_plant_fmu(Path(fmu), Path(map_path) if map_path else None, preset.dt_s,
                          scenario.excitation)


def bridge_preset(args: argparse.Namespace) -> Preset:
    """The preset with ``--mismatch``, ``--rate-hz`` and ``--watchdog-ms`` applied; a
    watchdog shorter than two ticks is refused (it would trip between commands)."""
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


def check_plant_options(args: argparse.Namespace) -> None:
    """The plant side's own options (hil loop, hil run)."""
    from hil.record.recorder import check_traffic_name
    from hil.record.signals_file import check_signals_name

    if not (math.isfinite(args.wait_dsp_s) and args.wait_dsp_s > 0):
        raise ConfigError(f"--wait-dsp-s must be a number of seconds > 0, got "
                          f"{args.wait_dsp_s:g}")
    if not (math.isfinite(args.spin_ms) and args.spin_ms >= 0):
        raise ConfigError(f"--spin-ms must be >= 0, got {args.spin_ms:g}")
    check_traffic_name(args.traffic)
    check_signals_name(args.signals)
    if not isinstance(getattr(args, "start_safe", False), bool):
        raise ConfigError(f"start_safe must be True or False, got {args.start_safe!r}")


def start_safe_of(args: argparse.Namespace,
                  carried: StartSafe | None = None) -> StartSafe | None:
    """The StartSafe of a plant run (hil.run.start_safe): ``carried`` (a Bench's previous
    run ended safe), else "asked" by ``--start-safe``, else None (the run starts running)."""
    if carried is not None:
        return carried
    return StartSafe("asked") if getattr(args, "start_safe", False) else None


def check_dsp_options(args: argparse.Namespace) -> None:
    """The software DSP's own options (hil loop, hil dsp)."""
    after = getattr(args, "reenable_after_ms", None)
    if after is not None and not (math.isfinite(after) and after >= 0):
        raise ConfigError(f"--reenable-after-ms must be a number of ms >= 0, got {after:g}")
    idle = getattr(args, "idle_timeout_s", None)
    if idle is not None and not (math.isfinite(idle) and idle > 0):
        raise ConfigError(f"--idle-timeout-s must be a number of seconds > 0, got {idle:g}")


def prepare_bridge(args: argparse.Namespace) -> Prepared:
    """Check a bridge command's options (hil loop, run, dsp) and build its inputs; applies
    the process's real-time options (``--cpu``, ``--rt-priority``, ``--lock-memory``)."""
    from hil.config import scenarios
    from hil.config.bus_profile import load_bus_profile
    from hil.config.faults import parse_faults

    if args.controller != "dsp":  # hil loop, hil dsp: the software DSP's controller
        impl_c = getattr(args, "dsp_impl", "python") == "c"
        flag = "--dsp-impl c" if hasattr(args, "dsp_cpu") else "--impl c"
        check_controller(args, c_port_flag=flag if impl_c else None)
    preset = bridge_preset(args)
    if hasattr(args, "wait_dsp_s"):  # the plant side: hil loop, hil run
        check_plant_options(args)
    scenario = scenarios.build(scenario_spec(args), preset.dt_s)
    if hasattr(args, "wait_dsp_s"):
        check_ticks(scenario.duration_s, preset.rate_hz)
    check_dsp_options(args)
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
    return Prepared(preset, scenario, profile, faults)


def bridge_out(args: argparse.Namespace, command: str, p: Prepared) -> Path:
    """The run directory of a bridge run (new or empty, with room for it)."""
    return prepare_out(args, command, p.scenario.spec.label, duration_s=p.scenario.duration_s,
                       rate_hz=p.preset.rate_hz, traffic=True)


def sim(args: argparse.Namespace, live: Any = None) -> tuple[dict[str, Any], Path]:
    """``hil sim``: the offline closed loop; returns its summary and run directory.
    ``live``: a live status (hil.live.status.LiveStatus) to show the run's progress on."""
    from hil.config import scenarios
    from hil.live.status import sim_hook
    from hil.record.signals_file import check_signals_name
    from hil.run import sim as offline

    check_controller(args)
    if getattr(args, "start_safe", False):
        raise ConfigError("start_safe is for a run over the bus (hil loop, hil run): the "
                          "offline loop has no safety supervisor to start safe")
    preset = preset_from_args(args)
    spec = scenario_spec(args)
    check_signals_name(args.signals)
    scenario = scenarios.build(spec, preset.dt_s)
    check_ticks(scenario.duration_s, preset.rate_hz)
    plant_fmu = plant_fmu_from_args(args, preset, scenario)
    out = prepare_out(args, "sim", spec.label, duration_s=scenario.duration_s,
                      rate_hz=preset.rate_hz, traffic=False)
    result = offline.run_offline(
        preset, scenario, args.controller, out, quantize_wire=args.quantize_wire, seed=args.seed,
        keep_signals=False, signals_name=args.signals, dsp_impl=args.dsp_impl,
        plant_fmu=plant_fmu, status_line=None if live is None else sim_hook(
            live, preset.dt_s, tuple(scenario.window_s)),
    )
    return result.summary, out


def loop(args: argparse.Namespace, status_line: StatusLine = None,
         buses: tuple[can.BusABC, can.BusABC] | None = None,
         live: Any = None, on_out: OnOut = None,
         start_safe: StartSafe | None = None) -> tuple[dict[str, Any], Path]:
    """``hil loop``: plant and software DSP over the bus profile ``args.bus``; ``buses``:
    the two ends of an inline profile's channel, open already (a Bench's); ``live``: a
    live status (hil.live.status.LiveStatus) the loop's slack feeds; ``on_out``: called
    with the run directory once it exists, before the run starts (``--scope``);
    ``start_safe``: a safe state carried from a previous run (hil.run.start_safe.StartSafe)."""
    from hil.run import bridge

    p = prepare_bridge(args)
    status_line = _plant_hook(live, p) or status_line
    if args.dsp_impl == "c" and p.profile.host_dsp == "process":
        from hil.dspkit.process import check_bus

        check_bus(p.profile)
    plant_fmu = plant_fmu_from_args(args, p.preset, p.scenario)
    out = bridge_out(args, "loop", p)
    if on_out is not None:
        on_out(out)
    summary = bridge.run_loop(
        p.preset, p.scenario, p.profile, args.controller, out, mode=args.mode, faults=p.faults,
        traffic_name=args.traffic, signals_name=args.signals, wait_dsp_s=args.wait_dsp_s,
        reenable_after_ms=args.reenable_after_ms, spin_s=args.spin_ms / 1e3, seed=args.seed,
        status_line=status_line, dsp_cpu=args.dsp_cpu, dsp_impl=args.dsp_impl,
        dsp_rt=(args.rt_priority, args.lock_memory), buses=buses, plant_fmu=plant_fmu,
        start_safe=start_safe_of(args, start_safe),
    )
    return summary, out


def _plant_hook(live: Any, p: Prepared) -> StatusLine:
    """The plant side's hook into a live status (hil.live), None without one."""
    if live is None:
        return None
    from hil.live.status import plant_hook

    return plant_hook(live, p.scenario.duration_s, tuple(p.scenario.window_s))


def plant_labels(p: Prepared) -> dict[str, Any]:
    """summary.json's labels of a plant-side run against an external DSP."""
    return {"controller": "external DSP", "bus": p.profile.describe(),
            "faults": p.faults.as_dict()}


def plant(args: argparse.Namespace, status_line: StatusLine = None,
          bus: can.BusABC | None = None, live: Any = None, on_out: OnOut = None,
          start_safe: StartSafe | None = None,
          **run_options: Any) -> tuple[dict[str, Any], Path]:
    """``hil run``: the plant side only, against the DSP on the bus. ``bus`` is an open
    bus of ``args.bus`` (a :class:`hil.api.Bench`'s); without one it is opened and shut
    here. ``on_out`` as for :func:`loop`. ``start_safe``: a safe state carried from the
    previous run (a Bench's, hil.run.start_safe.StartSafe). ``run_options`` go on to
    :func:`hil.run.bridge.run_plant` (``on_tick``)."""
    from hil.bus.open import open_bus
    from hil.run import bridge

    # the plant side alone: no software DSP to name or pin (hil run has neither flag; a
    # Namespace of hil.api.options.namespace carries every option)
    args = argparse.Namespace(**{k: v for k, v in vars(args).items() if k != "dsp_cpu"})
    args.controller = "dsp"
    p = prepare_bridge(args)
    status_line = _plant_hook(live, p) or status_line
    plant_fmu = plant_fmu_from_args(args, p.preset, p.scenario)
    out = bridge_out(args, "run", p)
    if on_out is not None:
        on_out(out)
    own = bus is None
    bus = open_bus(p.profile) if bus is None else bus
    try:
        summary = bridge.run_plant(
            p.preset, p.scenario, bus, out, mode=args.mode, faults=p.faults,
            wait_dsp_s=args.wait_dsp_s, spin_s=args.spin_ms / 1e3, seed=args.seed,
            traffic_name=args.traffic, traffic_channel=p.profile.channel,
            signals_name=args.signals, status_line=status_line, labels=plant_labels(p),
            plant_fmu=plant_fmu, start_safe=start_safe_of(args, start_safe),
            **run_options,
        )
    finally:
        if own:
            bus.shutdown()
    return summary, out
