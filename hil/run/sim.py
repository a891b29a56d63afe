"""Offline closed loop: plant and software controller, no bus, as fast as Python goes.

Per tick k (t = k*dt_s): measure -> controller.update(t, measurement) -> plant.step, the
one tick of hil.loop.closed_loop.
With ``quantize_wire`` the measurement and the command pass through exactly the rounding
the CAN frames apply (protocol.quantize), so the result equals a lock-step run over a bus
(tests/hil/test_lockstep_equivalence.py proves it).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from hil.config.preset import Preset
from hil.config.scenarios import Scenario
from hil.loop.closed_loop import ClosedLoop
from hil.record.jsonio import write_json
from hil.record.metrics import run_metrics
from hil.record.signals_file import COLUMNS, SignalWriter
from hil.run import factory
from hil.run.summary import plant_counters, run_summary


@dataclass
class SimResult:
    summary: dict[str, Any]
    signals: dict[str, Any]
    out_dir: Path | None


def run_offline(
    preset: Preset,
    scenario: Scenario,
    controller_name: str,
    out_dir: Path | None,
    *,
    quantize_wire: bool = False,
    seed: int = 0,
) -> SimResult:
    """Run the closed loop for ``scenario.duration_s`` and write the run directory.

    Returns the summary (as written to ``summary.json``) and the signal columns; with
    ``out_dir`` None nothing is written (``loop_time_s`` is the closed loop alone,
    ``wall_time_s`` includes writing the run directory).
    """
    dt_s = preset.dt_s
    plant = factory.make_plant(preset, scenario, seed=seed)
    controller = factory.make_controller(preset, scenario, controller_name)
    controller.reset()
    loop = ClosedLoop(plant, controller, scenario.reference, dt_s, quantize_wire=quantize_wire)
    n_ticks = int(round(scenario.duration_s / dt_s))

    rows: list[tuple[float, ...]] = []
    wall0 = time.perf_counter()
    for k in range(n_ticks):
        rows.append(loop.tick(k))
    loop_s = time.perf_counter() - wall0

    data = np.array(rows, dtype=float).reshape(-1, len(COLUMNS))
    signals = {name: data[:, i] for i, name in enumerate(COLUMNS)}
    run_dir = None
    if out_dir is not None:
        run_dir = Path(out_dir)
        run_dir.mkdir(parents=True, exist_ok=True)
        writer = SignalWriter(run_dir / "signals.csv")
        for row in rows:
            writer.append(row)
        writer.close()
    wall_s = time.perf_counter() - wall0
    summary = run_summary(
        preset, scenario, mode="offline", labels={"controller": controller_name},
        metrics=run_metrics(signals, scenario), plant=plant_counters(plant),
        ended="completed", ticks=n_ticks, quantize_wire=quantize_wire, seed=seed,
        commands_clipped_to_wire_range=loop.clipped, loop_time_s=loop_s, wall_time_s=wall_s,
        dsp_model=preset.model.as_dict(),
    )
    if run_dir is not None:
        write_json(run_dir / "summary.json", summary)
    return SimResult(summary, signals, run_dir)
