"""Composes a bridge run: bus, fault injection, plant side, software DSP, recording.

Three roles (hil.cli.bridge):
- ``run_plant``: the plant side only, against whatever DSP is on the bus;
- ``run_dsp`` (hil/run/dsp.py): the software DSP only (its own process);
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
import subprocess
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import can

import protocol
from hil.bus.faults import FaultyBus
from hil.bus.open import open_bus
from hil.config.bus_profile import BusProfile
from hil.config.faults import FaultSpec
from hil.config.preset import Preset
from hil.config.scenarios import Scenario
from hil.errors import PlantFault
from hil.loop.clock import Clock, MonotonicClock
from hil.loop.plant_side import PlantSide, wait_for_dsp
from hil.record.jsonio import write_json
from hil.record.metrics import RunMetrics
from hil.record.recorder import Recorder
from hil.run import dsp_child, factory
from hil.run import start_safe as starting
from hil.run.dsp import SoftwareDsp, make_dsp
from hil.run.interrupt import stop_on_signals
from hil.run.outcome import EXIT_CODES, crash_cause, dsp_died, exit_code_of, plant_outcome
from hil.run.progress import running_summary
from hil.run.summary import cut_off, loop_section, plant_counters, run_summary

MODES = ("realtime", "lockstep")
WAIT_DSP_S = 10.0  # default of --wait-dsp-s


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
    wait_dsp_s: float = WAIT_DSP_S,
    spin_s: float = 0.002,
    seed: int = 0,
    status_line: Callable[[PlantSide, RunMetrics], None] | None = None,
    labels: dict[str, Any] | None = None,
    traffic_name: str = "traffic.log",
    on_tick: Callable[[int], None] | None = None,
    traffic_channel: str = "can0",
    signals_name: str = "signals.csv",
    plant_fmu: Any = None,
    start_safe: starting.StartSafe | None = None,
) -> dict[str, Any]:
    """Run the plant side until the scenario ends or a fatal fault; returns the summary.

    ``start_safe`` (hil.run.start_safe): the run starts in the safe state, zero torque
    until the DSP's re-enable handshake (a previous run's safe state, carried by
    hil.api.Bench, or ``--start-safe``); summary.json's ``loop.start_safe`` says when it
    was left, and a run that never left it ends ``fault`` (cause ``not_reenabled``).

    ``plant_fmu`` (hil.fmi.plant_fmu.FmuSource) is the plant as an FMU; one that fails
    mid-run is handled as a dying DSP is: the safe state (zero torque, fault
    ``plant_fmu``), an event with the FMU's message, the run ended, every row kept.

    ``on_tick(k)`` is called after every step (tests and tools inject frames with it).
    ``status_line(side, metrics)`` is the live status (hil.live): called in the loop's
    slack a few times a second (PlantSide), and once more after the last tick.
    The metrics are accumulated as the recorder writes each row (in the loop's slack), so
    nothing is read back at the end whatever the run's length.
    """
    if mode not in MODES:
        raise ValueError(f"mode must be one of {MODES}, got {mode!r}")
    clock = clock or MonotonicClock()
    faults = faults or FaultSpec()
    metrics = RunMetrics(scenario, wire_limit_nm=protocol.TORQUE_RANGE_NM[1])
    recorder = Recorder(out_dir, traffic_name, channel=traffic_channel,
                        signals_name=signals_name, observers=(metrics.add,))
    # summary.json from the start ("ended": "running"), refreshed in the loop's slack: a
    # process killed outright leaves a directory hil recover makes whole (hil.run.recover)
    running = running_summary(preset, scenario, out_dir, mode=mode, labels=labels or {},
                              signals_name=signals_name, background=True,
                              traffic_file=recorder.traffic_path.name)
    side: PlantSide | None = None
    wrapped = bus
    cpu0, wall0 = time.process_time(), time.perf_counter()
    crash, error = None, None
    n_ticks = int(round(scenario.duration_s / preset.dt_s))
    try:
        if faults.on_bus:
            wrapped = FaultyBus(bus, faults, tick=lambda: side.k if side else 0)
        plant = factory.make_plant(preset, scenario, seed=seed, plant_fmu=plant_fmu)
        side = PlantSide(wrapped, plant, scenario.reference, preset.bridge, recorder, clock,
                         idle=idle, on_tick=on_tick,
                         refresh=lambda k: running.refresh(k, recorder.signals.rows_written))
        if start_safe is not None:
            side.supervisor.start_safe(0.0, start_safe.detail())

        def request_stop(name: str) -> None:
            assert side is not None
            side.stop_reason = "interrupted"

        hook = None if status_line is None else (lambda s: status_line(s, metrics))
        with stop_on_signals(request_stop):
            if not wait_for_dsp(side, wait_dsp_s):
                side.stop_reason = "no_dsp"
                side.event("no_dsp", f"no DSP heard on the bus within {wait_dsp_s:g} s")
            elif mode == "realtime":
                side.run_realtime(n_ticks, spin_s, hook)
            else:
                side.run_lockstep(n_ticks, preset.bridge.lockstep_timeout_s, spin_s, hook)
        if side.stop_reason == "interrupted":
            side.supervisor.trip(side.k * preset.dt_s, "interrupted", "SIGINT/SIGTERM")
    except PlantFault as exc:  # the FMU plant failed: safe state, as for a dying DSP
        assert side is not None
        side.event("plant_fmu", str(exc))
        side.supervisor.trip(exc.t_s, "plant_fmu", str(exc))
        side.stop_reason = "plant_fmu"
    except Exception as exc:  # noqa: BLE001 - every way out must leave a complete record
        crash = crash_cause(exc, side.k * preset.dt_s if side else 0.0)
        error = crash["detail"]
        if side is not None:
            side.event("crash", error)
    finally:
        if side is not None:
            with contextlib.suppress(Exception):
                side.finish()
        recorder.close()
        if status_line is not None and side is not None:
            with contextlib.suppress(Exception):  # the status must not lose the record
                status_line(side, metrics)  # the last ticks, all rows written
        running.close()  # its thread's last write done: the final summary replaces it
        with contextlib.suppress(Exception):
            if wrapped is not bus:
                # the caller owns ``bus`` (a hil.api.Bench runs many runs on it): end the
                # fault wrapper only, not through BusWrapper.shutdown, which shuts the inner
                can.BusABC.shutdown(wrapped)
    wall_s = time.perf_counter() - wall0
    cpu_s = time.process_time() - cpu0
    summary = plant_summary(preset, scenario, side, recorder, metrics, mode, crash,
                            wall_s, cpu_s, n_ticks, wrapped, labels or {}, start_safe)
    if plant_fmu is not None:
        summary["plant_fmu"] = plant_fmu.describe()
    write_json(Path(out_dir) / "summary.json", summary)
    return summary


def plant_summary(preset: Preset, scenario: Scenario, side: PlantSide | None, recorder: Recorder,
                  metrics: RunMetrics, mode: str, crash: dict[str, Any] | None, wall_s: float,
                  cpu_s: float, n_ticks: int, bus: can.BusABC, labels: dict[str, Any],
                  start_safe: starting.StartSafe | None = None) -> dict[str, Any]:
    """summary.json of a plant run; ``ended``, ``exit_code`` and ``cause`` by
    hil.run.outcome from how the loop stopped, its first safe state, or ``crash``, and
    (hil.run.start_safe) a safe state it started in and never left."""
    ended, found = plant_outcome(side.stop_reason if side else None, recorder.notable_events,
                                 crash)
    loop = loop_section(side, recorder, n_ticks, bus, wall_s, cpu_s) if side else {}
    if loop:
        loop["commands_at_wire_limit"] = metrics.commands_at_wire_limit()
        loop["start_safe"] = starting.section(start_safe, side.supervisor, preset.dt_s,
                                              loop["ticks"])
        held = starting.not_reenabled(loop)
        if held is not None and ended == "completed":
            ended, found = "fault", held
    return run_summary(preset, scenario, mode=mode, labels=labels, metrics=metrics.result(),
                       error_trends=metrics.error_trends(),
                       plant=plant_counters(side.plant) if side else {}, ended=ended,
                       loop=loop, cut_off=cut_off(scenario, metrics.rows, preset.dt_s),
                       error=crash["detail"] if crash else None,
                       exit_code=exit_code_of(ended), cause=found)


def _dsp_died(summary: dict[str, Any], faults: FaultSpec, dt_s: float, how: str) -> None:
    """The cause becomes the DSP's death: at the injected ``dsp_kill_at_s`` if there was
    one, else one tick after its last valid command reached the plant."""
    if faults.dsp_kill_at_s is not None:
        t_s, how = faults.dsp_kill_at_s, f"{how} (--faults dsp_kill_at_s={faults.dsp_kill_at_s:g})"
    else:
        t_s = (summary.get("loop") or {}).get("last_command_s") or 0.0
        t_s += dt_s
    dsp_died(summary, t_s, how)


def run_with_inline_dsp(
    preset: Preset,
    scenario: Scenario,
    plant_bus: can.BusABC,
    dsp_bus: can.BusABC,
    controller_name: str,
    out_dir: Path,
    *,
    clock: Clock,
    faults: FaultSpec,
    reenable_after_ms: float | None = None,
    patch_dsp: Callable[[SoftwareDsp], None] | None = None,
    dsp_impl: str = "python",
    **plant_options: Any,
) -> tuple[dict[str, Any], SoftwareDsp]:
    """Plant side and software DSP in one thread: the DSP answers in the plant's ``idle``.

    No thread switch, so Python's GIL and its 5 ms switch interval never sit in the loop.
    ``plant_options`` go to :func:`run_plant`; ``patch_dsp`` may alter the DSP first (tests);
    ``dsp_impl`` "c" answers with the DSP kit's C (hil.dspkit) instead of the Python DSP.
    Returns the summary (with its ``dsp`` section, as written to summary.json) and the DSP.
    """
    dsp = make_dsp(dsp_bus, preset, scenario, controller_name, clock, faults, reenable_after_ms,
                   impl=dsp_impl)
    if patch_dsp is not None:
        patch_dsp(dsp)

    def idle() -> None:
        dsp.service(0.0)
        dsp.heartbeat()

    summary = run_plant(preset, scenario, plant_bus, out_dir, clock=clock, faults=faults,
                        idle=idle, **plant_options)
    summary["dsp"] = {"answered": dsp.answered, "rejected": dict(dsp.rejected),
                      "clipped": dsp.clipped, "error": dsp.error, "killed": dsp.dead,
                      "model": preset.model.as_dict()}
    if dsp.dead:
        _dsp_died(summary, faults, preset.dt_s, "the software DSP was killed")
    write_json(Path(out_dir) / "summary.json", summary)
    return summary, dsp


def inline_buses(profile: BusProfile) -> tuple[can.BusABC, can.BusABC]:
    """The plant's and the DSP's ends of a channel private to this process and moment."""
    channel = f"{profile.channel}-{os.getpid()}-{time.monotonic_ns()}"
    return open_bus(profile, channel), open_bus(profile, channel)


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
    status_line: Callable[[PlantSide, RunMetrics], None] | None = None,
    dsp_cpu: int | None = None,
    traffic_name: str = "traffic.log",
    dsp_impl: str = "python",
    dsp_rt: tuple[int | None, bool] = (None, False),
    signals_name: str = "signals.csv",
    wait_dsp_s: float = WAIT_DSP_S,
    buses: tuple[can.BusABC, can.BusABC] | None = None,
    plant_fmu: Any = None,
    start_safe: starting.StartSafe | None = None,
) -> dict[str, Any]:
    """Plant and software DSP on one bus profile (hil loop); ``start_safe`` as for
    :func:`run_plant`.

    ``buses`` (inline profiles only): the plant's and the DSP's ends of one channel, open
    already (hil.api.Bench opens them once for many runs); without them a private channel
    is opened for this run and shut after it.

    ``host_dsp: inline`` profiles run the DSP in the plant's thread; the others start it
    as a child process (:mod:`hil.run.dsp_child`, pinned to ``dsp_cpu`` if given, with the
    real-time knobs ``dsp_rt`` = (SCHED_FIFO priority or None, lock memory)), which the
    plant waits ``wait_dsp_s`` for before tick 0. ``dsp_impl`` "c" hosts the DSP kit's C
    instead (ctypes inline, ``stabilizer-dsp`` as the child on SocketCAN).
    """
    faults = faults or FaultSpec()
    clock = MonotonicClock()
    labels = {"controller": controller_name, "bus": profile.describe(),
              "dsp_host": profile.host_dsp, "faults": faults.as_dict()}
    plant_options: dict[str, Any] = {
        "mode": mode, "spin_s": spin_s, "seed": seed, "status_line": status_line,
        "labels": labels, "traffic_name": traffic_name, "traffic_channel": profile.channel,
        "signals_name": signals_name, "wait_dsp_s": wait_dsp_s, "plant_fmu": plant_fmu,
        "start_safe": start_safe}
    if profile.host_dsp == "inline":
        plant_bus, dsp_bus = buses or inline_buses(profile)
        try:
            summary, _ = run_with_inline_dsp(
                preset, scenario, plant_bus, dsp_bus, controller_name, out_dir, clock=clock,
                faults=faults, reenable_after_ms=reenable_after_ms, dsp_impl=dsp_impl,
                **plant_options)
        finally:
            if buses is None:
                plant_bus.shutdown()
                dsp_bus.shutdown()
        return summary
    if buses is not None:
        raise ValueError(f"buses are for a profile whose DSP runs inline, not "
                         f"{profile.describe()}")

    # the DSP in its own process, on the same bus
    plant_bus = open_bus(profile)
    child = dsp_child.spawn(dsp_child.DspChildConfig.of(
        preset, scenario, profile, controller_name, faults, reenable_after_ms, dsp_cpu,
        dsp_impl, rt_priority=dsp_rt[0], lock_memory=dsp_rt[1]), out_dir)
    try:
        summary = run_plant(preset, scenario, plant_bus, out_dir, clock=clock, faults=faults,
                            **plant_options)
    finally:
        plant_bus.shutdown()
        try:
            rc = child.wait(timeout=5.0)
        except subprocess.TimeoutExpired:
            child.terminate()
            rc = child.wait(timeout=5.0)
    summary["dsp"] = {"exit_code": rc, "model": preset.model.as_dict()}
    if rc in (EXIT_CODES["killed"], -9):  # killed: the injected kill exits 137; SIGKILL, OOM
        _dsp_died(summary, faults, preset.dt_s, f"the DSP process died (exit code {rc})")
    write_json(Path(out_dir) / "summary.json", summary)
    return summary
