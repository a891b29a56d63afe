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
from hil.loop.closed_loop import ClosedLoop
from hil.record.jsonio import write_json
from hil.record.metrics import RunMetrics
from hil.record.signals_file import COLUMNS, signal_writer
from hil.run import factory
from hil.run.interrupt import stop_on_signals
from hil.run.outcome import exit_code_of
from hil.run.summary import cut_off, plant_counters, run_summary

FLUSH_EVERY = 256  # rows handed to the signals file at a time
STATUS_CHECK_TICKS = 64  # the clock is looked at for the live status every this many ticks
STATUS_EVERY_S = 0.25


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
    status_line: Callable[[int, int, RunMetrics], None] | None = None,
    clock: Callable[[], float] = time.perf_counter,
) -> SimResult:
    """Run the closed loop for ``scenario.duration_s`` and write the run directory.

    Returns the summary (as written to ``summary.json``) and, with ``keep_signals``, the
    signal columns; with ``out_dir`` None nothing is written (``loop_time_s`` is the closed
    loop alone, ``wall_time_s`` includes writing the run directory).
    ``status_line(k, n_ticks, metrics)`` (the live status, hil.live) is called at most every
    ``STATUS_EVERY_S`` of ``clock`` (looked at every ``STATUS_CHECK_TICKS``), at each tenth
    of the run and at the end.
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
    if run_dir is not None:
        run_dir.mkdir(parents=True, exist_ok=True)
        writer = signal_writer(run_dir / signals_name, observers=(metrics.add,))
    observe = metrics.add if writer is None else None
    rows: list[tuple[float, ...]] | None = [] if keep_signals else None
    stop: list[str] = []

    wall0 = time.perf_counter()
    next_status_s = clock()
    next_tenth_k = n_ticks // 10  # and at each tenth of the run (the log's plain lines)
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
                    if writer.pending >= FLUSH_EVERY:
                        writer.flush()
                elif observe is not None:
                    observe(row)
                if status_line is not None and k + 1 < n_ticks and (k + 1 >= next_tenth_k or (
                        k % STATUS_CHECK_TICKS == 0 and clock() >= next_status_s)):
                    next_status_s = clock() + STATUS_EVERY_S
                    while next_tenth_k <= k + 1:
                        next_tenth_k += max(1, n_ticks // 10)
                    status_line(k + 1, n_ticks, metrics)
            else:
                k = n_ticks
            loop_s = time.perf_counter() - wall0
        finally:
            if writer is not None:
                writer.close()
    ticks = k
    if status_line is not None:
        status_line(ticks, n_ticks, metrics)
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
        exit_code=exit_code_of(ended), cause=None,
        dsp_model=preset.model.as_dict(),
    )
    if run_dir is not None:
        write_json(run_dir / "summary.json", summary)
    return SimResult(summary, signals, run_dir)
