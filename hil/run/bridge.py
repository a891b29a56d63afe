"""Composes a bridge run: bus, fault injection, plant side, software DSP, recording.

Three roles (hil.cli.bridge):
- ``run_plant``: the plant side only, against whatever DSP is on the bus;
- ``run_dsp``: the software DSP only (its own process);
- ``run_loop``: both. Where the bus profile says ``host_dsp: inline`` (python-can's
  in-process virtual bus) the DSP answers in the plant loop's own thread: no thread
  switch, so Python's GIL and its 5 ms switch interval never sit in the loop. Otherwise
  ``hil dsp`` runs as a child process on the same bus.

Every way out of a plant run (completed, a fault, SIGINT/SIGTERM, a bus that goes away,
an exception) ends in the same ``finally``: zero torque, the recording flushed to the last
tick, ``summary.json`` saying how it ended.
"""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import can

from hil.bus.faults import FaultyBus
from hil.bus.open import open_bus
from hil.config.bus_profile import BusProfile
from hil.config.faults import FaultSpec
from hil.config.preset import Preset
from hil.config.scenarios import Scenario
from hil.errors import BusError
from hil.loop import rt
from hil.loop.clock import Clock, MonotonicClock
from hil.loop.dsp_side import DspSide
from hil.loop.plant_side import PlantSide, wait_for_dsp
from hil.record.jsonio import write_json
from hil.record.metrics import run_metrics
from hil.record.recorder import Recorder
from hil.record.signals_file import read_signals
from hil.run import factory

MODES = ("realtime", "lockstep")
EXIT_OK, EXIT_FAULT, EXIT_INTERRUPTED = 0, 1, 130


@contextlib.contextmanager
def stop_on_signals(request_stop: Callable[[str], None]) -> Iterator[None]:
    """SIGINT and SIGTERM ask the loop to stop at the end of the tick (main thread only)."""
    if sys.platform == "win32" or not _is_main_thread():
        yield
        return
    previous = {}

    def handler(signum: int, _frame: Any) -> None:
        request_stop(signal.Signals(signum).name)

    for sig in (signal.SIGINT, signal.SIGTERM):
        previous[sig] = signal.signal(sig, handler)
    try:
        yield
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old)


def _is_main_thread() -> bool:
    import threading

    return threading.current_thread() is threading.main_thread()


def make_dsp(bus: can.BusABC, preset: Preset, scenario: Scenario, controller_name: str,
             clock: Clock, faults: FaultSpec, reenable_after_ms: float | None,
             on_kill: Callable[[], None] | None = None) -> DspSide:
    controller = factory.make_controller(preset, scenario, controller_name)
    controller.reset()
    return DspSide(bus, controller, preset.dt_s, clock, faults=faults,
                   status_period_ms=preset.bridge.status_period_ms,
                   reenable_after_ms=reenable_after_ms,
                   max_delta_counter=preset.bridge.max_delta_counter, on_kill=on_kill)


def run_plant(
    preset: Preset,
    scenario: Scenario,
    bus: can.BusABC,
    out_dir: Path,
    *,
    mode: str = "realtime",
    clock: Clock | None = None,
    faults: FaultSpec | None = None,
    idle: Callable[[], None] | None = None,
    wait_dsp_s: float = 10.0,
    spin_s: float = 0.002,
    seed: int = 0,
    status_line: Callable[[PlantSide], None] | None = None,
    labels: dict[str, Any] | None = None,
    traffic_name: str = "traffic.log",
    on_tick: Callable[[int], None] | None = None,
    traffic_channel: str = "can0",
) -> dict[str, Any]:
    """Run the plant side until the scenario ends or a fatal fault; returns the summary.

    ``on_tick(k)`` is called after every step (tests and tools inject frames with it).
    """
    if mode not in MODES:
        raise ValueError(f"mode must be one of {MODES}, got {mode!r}")
    clock = clock or MonotonicClock()
    faults = faults or FaultSpec()
    recorder = Recorder(out_dir, traffic_name, channel=traffic_channel)
    side: PlantSide | None = None
    wrapped = bus
    cpu0, wall0 = time.process_time(), time.perf_counter()
    ended, error = "completed", None
    n_ticks = int(round(scenario.duration_s / preset.dt_s))
    try:
        if faults.on_bus:
            wrapped = FaultyBus(bus, faults, tick=lambda: side.k if side else 0)
        side = PlantSide(wrapped, preset, scenario, recorder, clock, seed=seed, idle=idle,
                         on_tick=on_tick)

        def request_stop(name: str) -> None:
            assert side is not None
            side.stop_reason = "interrupted"

        with stop_on_signals(request_stop):
            if not wait_for_dsp(side, wait_dsp_s):
                side.stop_reason = "no_dsp"
                side.event("no_dsp", f"no DSP heard on the bus within {wait_dsp_s:g} s")
            elif mode == "realtime":
                side.run_realtime(n_ticks, spin_s, status_line)
            else:
                side.run_lockstep(n_ticks, preset.bridge.lockstep_timeout_ms / 1e3, spin_s)
        if side.stop_reason:
            ended = side.stop_reason
            if ended == "interrupted":
                side.supervisor.trip(side.k * preset.dt_s, "interrupted", "SIGINT/SIGTERM")
    except Exception as exc:  # noqa: BLE001 - every way out must leave a complete record
        ended, error = "crashed", f"{type(exc).__name__}: {exc}"
        if side is not None:
            side.event("crash", error)
    finally:
        if side is not None:
            with contextlib.suppress(Exception):
                side.finish()
        recorder.close()
        with contextlib.suppress(Exception):
            if wrapped is not bus:
                wrapped.shutdown()
    wall_s = time.perf_counter() - wall0
    cpu_s = time.process_time() - cpu0
    summary = plant_summary(preset, scenario, side, recorder, mode, ended, error, wall_s, cpu_s,
                            n_ticks, wrapped, labels or {})
    write_json(Path(out_dir) / "summary.json", summary)
    return summary


def plant_summary(preset: Preset, scenario: Scenario, side: PlantSide | None, recorder: Recorder,
                  mode: str, ended: str, error: str | None, wall_s: float, cpu_s: float,
                  n_ticks: int, bus: can.BusABC, labels: dict[str, Any]) -> dict[str, Any]:
    signals = read_signals(recorder.run_dir / "signals.csv")
    faults = sorted(side.supervisor.faults) if side else []
    had_fault = bool(side and side.supervisor.first_fault)
    exit_code = EXIT_INTERRUPTED if ended == "interrupted" else (
        EXIT_OK if ended == "completed" and not had_fault else EXIT_FAULT)
    st = side.stats if side else None
    loop: dict[str, Any] = {}
    if st is not None and side is not None:
        loop = {
            "ticks": st.ticks,
            "ticks_planned": n_ticks,
            "overruns": st.overruns,
            "tick_late_us": st.tick_late_us.summary(),
            "tick_work_us": st.work_us.summary(),
            "rtt_us": st.rtt_us.summary(),
            "commands_on_time": st.commands_on_time,
            "commands_late": st.commands_late,
            "commands_missing": st.commands_missing,
            "commands_ahead": st.commands_ahead,
            "fraction_on_time": st.commands_on_time / st.ticks if st.ticks else None,
            "rejected": dict(st.rejected),
            "send_errors": st.send_errors,
            "recv_errors": st.recv_errors,
            "safe_state_entries": side.supervisor.safe_entries,
            "reenables": side.supervisor.reenables,
            "first_fault": side.supervisor.first_fault,
            "faults_active_at_end": faults,
            "frames_logged": recorder.frames_logged,
            "rows_logged": recorder.signals.rows_written,
            "events_logged": recorder.events_logged,
            "wall_time_s": wall_s,
            "loop_time_s": st.loop_s,
            "cpu_percent": 100.0 * cpu_s / wall_s if wall_s > 0 else None,
            "rt": rt.in_force(),  # the knobs in force for the loop thread (hil.loop.rt)
        }
        if st.os:
            loop["os"] = st.os  # what the machine took from the loop (hil.loop.osstat)
        if isinstance(bus, FaultyBus):
            loop["injected"] = dict(bus.injected)
    return {
        "mode": mode,
        **labels,
        "preset": preset.name,
        "scenario": scenario.spec.label,
        "rate_hz": preset.rate_hz,
        "duration_s": scenario.duration_s,
        "window_s": list(scenario.window_s),
        "metrics": run_metrics(signals, scenario) if len(signals.get("t_s", [])) else {
            "az": None, "el": None},
        "plant": factory.plant_counters(side.plant) if side else {},
        "loop": loop,
        "ended": ended,
        "error": error,
        "exit_code": exit_code,
    }


def run_loop(
    preset: Preset,
    scenario: Scenario,
    profile: BusProfile,
    controller_name: str,
    out_dir: Path,
    *,
    mode: str = "realtime",
    faults: FaultSpec | None = None,
    reenable_after_ms: float | None = None,
    spin_s: float = 0.002,
    seed: int = 0,
    status_line: Callable[[PlantSide], None] | None = None,
    dsp_argv: list[str] | None = None,
    traffic_name: str = "traffic.log",
) -> dict[str, Any]:
    """Plant and software DSP on one bus profile (hil loop)."""
    faults = faults or FaultSpec()
    clock = MonotonicClock()
    labels = {"controller": controller_name, "bus": profile.describe(),
              "dsp_host": profile.host_dsp, "faults": faults.as_dict()}
    if profile.host_dsp == "inline":
        channel = f"{profile.channel}-{os.getpid()}-{time.monotonic_ns()}"  # private to this run
        plant_bus = open_bus(profile, channel)
        dsp_bus = open_bus(profile, channel)
        try:
            dsp = make_dsp(dsp_bus, preset, scenario, controller_name, clock, faults,
                           reenable_after_ms)

            def idle() -> None:
                dsp.service(0.0)
                dsp.heartbeat()

            summary = run_plant(preset, scenario, plant_bus, out_dir, mode=mode, clock=clock,
                                faults=faults, idle=idle, spin_s=spin_s, seed=seed,
                                status_line=status_line, labels=labels,
                                traffic_name=traffic_name, traffic_channel=profile.channel)
            summary["dsp"] = {"answered": dsp.answered, "rejected": dict(dsp.rejected),
                              "clipped": dsp.clipped, "error": dsp.error, "killed": dsp.dead}
        finally:
            plant_bus.shutdown()
            dsp_bus.shutdown()
        write_json(Path(out_dir) / "summary.json", summary)
        return summary

    # the DSP in its own process, on the same bus
    plant_bus = open_bus(profile)
    child = subprocess.Popen([sys.executable, "-m", "hil", "dsp", *(dsp_argv or [])],
                             stdin=subprocess.DEVNULL)
    try:
        summary = run_plant(preset, scenario, plant_bus, out_dir, mode=mode, clock=clock,
                            faults=faults, spin_s=spin_s, seed=seed, status_line=status_line,
                            labels=labels, traffic_name=traffic_name,
                            traffic_channel=profile.channel)
    finally:
        plant_bus.shutdown()
        try:
            rc = child.wait(timeout=5.0)
        except subprocess.TimeoutExpired:
            child.terminate()
            rc = child.wait(timeout=5.0)
    summary["dsp"] = {"exit_code": rc}
    write_json(Path(out_dir) / "summary.json", summary)
    return summary


def run_dsp(
    preset: Preset,
    scenario: Scenario,
    profile: BusProfile,
    controller_name: str,
    *,
    faults: FaultSpec | None = None,
    reenable_after_ms: float | None = None,
    idle_timeout_s: float | None = None,
    busy_poll: bool = False,
) -> tuple[str, DspSide]:
    """The software DSP as its own process (hil dsp); returns how it ended."""
    bus = open_bus(profile)
    stop: list[str] = []

    def kill() -> None:
        # a crash, not a shutdown: no goodbye frame, no cleanup
        os._exit(137)

    try:
        dsp = make_dsp(bus, preset, scenario, controller_name, MonotonicClock(),
                       faults or FaultSpec(), reenable_after_ms, on_kill=kill)
        with stop_on_signals(stop.append):
            how = dsp.serve(lambda: bool(stop), idle_timeout_s, busy_poll)
    except can.CanError as exc:
        raise BusError(f"bus {profile.describe()} failed: {exc}") from None
    finally:
        bus.shutdown()
    return how, dsp
