"""Offline closed loop: plant and software controller, no bus, as fast as Python goes.

Per tick k (t = k*dt_s): measure -> controller.update(t, measurement) -> plant.step, the
one tick of hil.loop.closed_loop.
With ``quantize_wire`` the measurement and the command pass through exactly the rounding
the CAN frames apply (protocol.quantize), so the result equals a lock-step run over a bus
(tests/hil/test_lockstep_equivalence.py proves it).

Memory is flat in the run's length: each row goes to the signals file as it is made and
the metrics are accumulated row by row (hil.record.metrics.RunMetrics); only with
``keep_signals`` (short runs of the tests, the benchmark and the reproduction) are the
columns also kept in memory. SIGINT/SIGTERM end the run at the end of a tick with a
complete run directory (``ended: interrupted``, exit code 130), as on the bridge.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

import protocol
from hil.config.preset import Preset
from hil.config.scenarios import Scenario
from hil.errors import PlantFault
from hil.loop.closed_loop import ClosedLoop
from hil.record.jsonio import write_json
from hil.record.metrics import RunMetrics
from hil.record.signals_file import COLUMNS, signal_writer
from hil.run import factory
from hil.run.interrupt import stop_on_signals
from hil.run.outcome import exit_code_of, plant_fault_cause
from hil.run.progress import running_summary
from hil.run.summary import cut_off, plant_counters, run_summary
from plant import Plant

FLUSH_EVERY = 256  # rows handed to the signals file at a time (at most 0.1 s of run: rows
# still in memory are what a killed process loses)
STATUS_CHECK_TICKS = 64  # the clock is looked at for the live status every this many ticks
STATUS_EVERY_S = 0.25


def _compiled(plant: Any, controller: Any, quantize_wire: bool) -> Any:
    """hil sim's compiled path (the C law and the C plant, hil.dspkit.sim_block) when it
    applies: --dsp-impl c without --quantize-wire, a C compiler for the plant kernel, the
    built-in plant (not an FMU)."""
    if not hasattr(controller, "host") or not isinstance(plant, Plant):
        return None
    from hil.dspkit import sim_block

    return sim_block.CompiledLoop(plant, controller) if sim_block.available(
        plant, controller, quantize_wire) else None


class _Sink:
    """Where the rows go, in the order made: the kept columns, the signals file (handed to
    the OS at most 0.1 s of run behind) or, without one, the streaming metrics; every 0.5 s
    of run the running summary.json (hil.run.progress: what hil recover needs after a
    kill); and the live status (``status``: ``status_line(k, n_ticks, metrics)``, at most
    every STATUS_EVERY_S of ``clock``, looked at every STATUS_CHECK_TICKS, and at each
    tenth of the run). ``ticks`` counts the rows taken."""

    def __init__(self, rows: list | None, writer: Any, observe: Any, running: Any,
                 flush_every: int, status: tuple[Any, Callable[[], float], int, Any]) -> None:
        self.rows, self.writer, self.observe, self.running = rows, writer, observe, running
        self.flush_every = flush_every
        self.refresh_at = running.every_ticks if running is not None else None
        self.ticks = 0
        self.status_line, self.clock, self.n_ticks, self.metrics = status
        self.next_status_s = self.clock()
        self.next_tenth_k = self.n_ticks // 10  # and at each tenth (the log's plain lines)

    def add(self, row: Any) -> None:
        if self.rows is not None:
            self.rows.append(row)
        writer = self.writer
        if writer is not None:
            writer.append(row)
            if writer.pending >= self.flush_every:
                writer.flush()
        elif self.observe is not None:
            self.observe(row)
        self.ticks += 1
        if self.refresh_at is not None and self.ticks >= self.refresh_at:
            writer.flush()
            self.running.refresh(self.ticks, writer.rows_written)
            self.refresh_at = self.running.next_tick
        if self.status_line is not None:
            self._status()

    def _status(self) -> None:
        k = self.ticks
        if k < self.n_ticks and (k >= self.next_tenth_k or (
                (k - 1) % STATUS_CHECK_TICKS == 0 and self.clock() >= self.next_status_s)):
            self.next_status_s = self.clock() + STATUS_EVERY_S
            while self.next_tenth_k <= k:
                self.next_tenth_k += max(1, self.n_ticks // 10)
            self.status_line(k, self.n_ticks, self.metrics)


def _run_ticks(loop: ClosedLoop, n_ticks: int, stop: list[str], sink: _Sink) -> int:
    """The closed loop tick by tick; the ticks run (fewer only on SIGINT/SIGTERM)."""
    for k in range(n_ticks):
        if stop:
            return k
        sink.add(loop.tick(k))
    return n_ticks


def _run_compiled(loop: Any, n_ticks: int, stop: list[str], sink: _Sink) -> int:
    """The compiled loop a block at a time, each block's rows handed on as the tick loop
    hands them; the ticks run (a block ends early only on SIGINT/SIGTERM)."""
    from hil.dspkit.sim_block import BLOCK_TICKS

    k = 0
    while k < n_ticks and not stop:
        block = loop.block(min(BLOCK_TICKS, n_ticks - k)).tolist()
        k += len(block)
        for row in block:
            sink.add(row)
        if sink.writer is not None:
            sink.writer.flush()
    return k


@dataclass
class SimResult:
    summary: dict[str, Any]
    signals: dict[str, Any] | None  # the columns, with keep_signals only
    out_dir: Path | None


def run_offline(
    preset: Preset,
    scenario: Scenario,
    controller_name: str,
    out_dir: Path | None,
    *,
    quantize_wire: bool = False,
    seed: int = 0,
    keep_signals: bool = True,
    signals_name: str = "signals.csv",
    dsp_impl: str = "python",
    plant_fmu: Any = None,
    status_line: Callable[[int, int, RunMetrics], None] | None = None,
    clock: Callable[[], float] = time.perf_counter,
) -> SimResult:
    """Run the closed loop for ``scenario.duration_s`` and write the run directory.

    Returns the summary (as written to ``summary.json``) and, with ``keep_signals``, the
    signal columns; with ``out_dir`` None nothing is written (``loop_time_s`` is the closed
    loop alone, ``wall_time_s`` includes writing the run directory). ``dsp_impl`` "c" runs
    the law's C port (the DSP kit's double build, hil.dspkit.controller) instead of the
    Python class. ``plant_fmu`` (hil.fmi.plant_fmu.FmuSource) is the plant as an FMU; if it
    fails mid-run the run ends there (``ended: fault``, cause ``plant_fmu``), every row
    made so far written.
    ``status_line(k, n_ticks, metrics)`` (the live status, hil.live) is called at most every
    ``STATUS_EVERY_S`` of ``clock`` (looked at every ``STATUS_CHECK_TICKS``), at each tenth
    of the run and at the end.
    """
    dt_s = preset.dt_s
    plant = factory.make_plant(preset, scenario, seed=seed, plant_fmu=plant_fmu)
    controller = factory.make_dsp_controller(preset, scenario, controller_name, dsp_impl)
    controller.reset()
    loop = ClosedLoop(plant, controller, scenario.reference, dt_s, quantize_wire=quantize_wire)
    n_ticks = int(round(scenario.duration_s / dt_s))
    metrics = RunMetrics(scenario, wire_limit_nm=protocol.TORQUE_RANGE_NM[1])
    run_dir = Path(out_dir) if out_dir is not None else None
    writer = None
    running = None
    if run_dir is not None:
        run_dir.mkdir(parents=True, exist_ok=True)
        writer = signal_writer(run_dir / signals_name, observers=(metrics.add,))
        # summary.json from the start ("ended": "running"), refreshed every 0.5 s of run
        # between ticks: what hil recover needs after a kill (hil.run.recover)
        running = running_summary(preset, scenario, run_dir, mode="offline",
                                  labels={"controller": controller_name},
                                  signals_name=signals_name, quantize_wire=quantize_wire,
                                  seed=seed)
    rows: list[tuple[float, ...]] | None = [] if keep_signals else None
    sink = _Sink(rows, writer, metrics.add if writer is None else None, running,
                 max(1, min(FLUSH_EVERY, round(0.1 / dt_s))),
                 (status_line, clock, n_ticks, metrics))
    stop: list[str] = []

    compiled = _compiled(plant, controller, quantize_wire)
    wall0 = time.perf_counter()
    k = 0
    failed: PlantFault | None = None
    with stop_on_signals(stop.append):
        try:
            run = _run_ticks if compiled is None else _run_compiled
            k = run(compiled or loop, n_ticks, stop, sink)
        except PlantFault as exc:  # a failed FMU plant: its last row is kept, then the end
            failed = exc
            if exc.row is not None:
                sink.add(exc.row)
            k = sink.ticks
        except Exception as exc:
            if writer is not None and running is not None:
                writer.close()  # every row made, then a summary that is not "running"
                running.crashed(sink.ticks, exc, metrics=metrics.result(),
                                plant=plant_counters(plant if compiled is None else compiled),
                                cut_off=cut_off(scenario, sink.ticks, dt_s))
            raise
        finally:
            loop_s = time.perf_counter() - wall0
            if writer is not None:
                writer.close()
    ticks = k
    if status_line is not None:
        status_line(ticks, n_ticks, metrics)
    ended = "interrupted" if stop else "fault" if failed else "completed"
    signals = None
    if rows is not None:
        data = np.array(rows, dtype=float).reshape(-1, len(COLUMNS))
        signals = {name: data[:, i] for i, name in enumerate(COLUMNS)}
    wall_s = time.perf_counter() - wall0
    summary = run_summary(
        preset, scenario, mode="offline", labels={"controller": controller_name},
        metrics=metrics.result(), error_trends=metrics.error_trends(),
        plant=plant_counters(plant if compiled is None else compiled),
        ended=ended, ticks=ticks, ticks_planned=n_ticks, cut_off=cut_off(scenario, ticks, dt_s),
        signals_file=signals_name if run_dir is not None else None, quantize_wire=quantize_wire,
        seed=seed, commands_clipped_to_wire_range=loop.clipped,
        commands_clipped_by_controller=controller.saturation_count,
        commands_at_wire_limit=metrics.commands_at_wire_limit(),
        loop_time_s=loop_s, wall_time_s=wall_s,
        exit_code=exit_code_of(ended), cause=plant_fault_cause(failed),
        dsp_model=preset.model.as_dict(), dsp_impl=dsp_impl,
        plant_impl="python" if compiled is None else "c",
    )
    if plant_fmu is not None:
        summary["plant_impl"] = "fmu"
        summary["plant_fmu"] = plant_fmu.describe()
    if run_dir is not None:
        write_json(run_dir / "summary.json", summary)
    return SimResult(summary, signals, run_dir)
