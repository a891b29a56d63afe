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
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

import protocol
from hil.config.preset import Preset
from hil.config.scenarios import Scenario
from hil.loop.closed_loop import ClosedLoop
from hil.record.jsonio import write_json
from hil.record.metrics import RunMetrics
from hil.record.signals_file import COLUMNS, signal_writer
from hil.run import factory
from hil.run.dsp import EXIT_INTERRUPTED, EXIT_OK
from hil.run.interrupt import stop_on_signals
from hil.run.progress import running_summary
from hil.run.summary import cut_off, plant_counters, run_summary

FLUSH_EVERY = 256  # rows handed to the signals file at a time (at most 0.1 s of run: rows
# still in memory are what a killed process loses)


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
) -> SimResult:
    """Run the closed loop for ``scenario.duration_s`` and write the run directory.

    Returns the summary (as written to ``summary.json``) and, with ``keep_signals``, the
    signal columns; with ``out_dir`` None nothing is written (``loop_time_s`` is the closed
    loop alone, ``wall_time_s`` includes writing the run directory).
    """
    dt_s = preset.dt_s
    plant = factory.make_plant(preset, scenario, seed=seed)
    controller = factory.make_controller(preset, scenario, controller_name)
    controller.reset()
    loop = ClosedLoop(plant, controller, scenario.reference, dt_s, quantize_wire=quantize_wire)
    n_ticks = int(round(scenario.duration_s / dt_s))
    metrics = RunMetrics(scenario, wire_limit_nm=protocol.TORQUE_RANGE_NM[1])
    run_dir = Path(out_dir) if out_dir is not None else None
    writer = None
    running = None
    flush_every = max(1, min(FLUSH_EVERY, round(0.1 / dt_s)))
    if run_dir is not None:
        run_dir.mkdir(parents=True, exist_ok=True)
        writer = signal_writer(run_dir / signals_name, observers=(metrics.add,))
        # summary.json from the start ("ended": "running"), refreshed every 0.5 s of run
        # between ticks: what hil recover needs after a kill (hil.run.recover)
        running = running_summary(preset, scenario, run_dir, mode="offline",
                                  labels={"controller": controller_name},
                                  signals_name=signals_name, quantize_wire=quantize_wire,
                                  seed=seed)
    refresh_at = running.every_ticks if running is not None else n_ticks + 1
    observe = metrics.add if writer is None else None
    rows: list[tuple[float, ...]] | None = [] if keep_signals else None
    stop: list[str] = []

    wall0 = time.perf_counter()
    k = 0
    with stop_on_signals(stop.append):
        try:
            for k in range(n_ticks):
                if stop:
                    break
                row = loop.tick(k)
                if rows is not None:
                    rows.append(row)
                if writer is not None:
                    writer.append(row)
                    if writer.pending >= flush_every:
                        writer.flush()
                    if k + 1 >= refresh_at and running is not None:  # k + 1 ticks made
                        writer.flush()
                        running.refresh(k + 1, writer.rows_written)
                        refresh_at = running.next_tick
                elif observe is not None:
                    observe(row)
            else:
                k = n_ticks
            loop_s = time.perf_counter() - wall0
        except Exception as exc:
            if writer is not None and running is not None:
                writer.close()  # every row made, then a summary that is not "running"
                running.crashed(k, exc, metrics=metrics.result(), plant=plant_counters(plant),
                                cut_off=cut_off(scenario, k, dt_s))
            raise
        finally:
            if writer is not None:
                writer.close()
    ticks = k
    ended = "interrupted" if stop else "completed"
    signals = None
    if rows is not None:
        data = np.array(rows, dtype=float).reshape(-1, len(COLUMNS))
        signals = {name: data[:, i] for i, name in enumerate(COLUMNS)}
    wall_s = time.perf_counter() - wall0
    summary = run_summary(
        preset, scenario, mode="offline", labels={"controller": controller_name},
        metrics=metrics.result(), error_trends=metrics.error_trends(), plant=plant_counters(plant),
        ended=ended, ticks=ticks, ticks_planned=n_ticks, cut_off=cut_off(scenario, ticks, dt_s),
        signals_file=signals_name if run_dir is not None else None, quantize_wire=quantize_wire,
        seed=seed, commands_clipped_to_wire_range=loop.clipped,
        commands_clipped_by_controller=controller.saturation_count,
        commands_at_wire_limit=metrics.commands_at_wire_limit(),
        loop_time_s=loop_s, wall_time_s=wall_s,
        exit_code=EXIT_INTERRUPTED if stop else EXIT_OK,
        dsp_model=preset.model.as_dict(),
    )
    if run_dir is not None:
        write_json(run_dir / "summary.json", summary)
    return SimResult(summary, signals, run_dir)
