"""The tuner's runs: per-tick error and torque of a closed loop, stopped where it diverges.

tools/tune.py scores a gains set from these traces (its ``cost_from_runs``). Two ways to
run them, with one rule for the stop: a run ends at the first tick whose error passes
``diverge_error_rad`` (or is NaN) or whose torque is not finite (that tick recorded), after
the step that hits an end stop (that tick recorded), or before recording a tick whose
torque the controller refuses (ControllerError: a non-finite torque); such a run is not
``completed``.

- :func:`simulate`: one run of the Python law (the spec) on the scalar loop of
  hil.run.sim.run_offline (plant.Plant, hil.loop.closed_loop), as ``hil sim`` ticks.
- :func:`simulate_batch`: N runs of one scenario and seed, each with its own gains, on
  the batched engine (plant.batch.BatchPlant, the law's C port in the kit's host build,
  :class:`.kit_law.KitBatchLaw` with per-run gains): the code the DSP runs. A run that
  stops is held at zero torque (the safe state) and no longer recorded; the batch ends
  when every run has stopped. tests/engine/test_traces.py holds each run's cost equal to
  :func:`simulate`'s within the bound derived there.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from hil.controllers import ControllerError, Gains

__all__ = ["Run", "simulate", "simulate_batch"]


@dataclass
class Run:
    """Per-tick records of one closed-loop run (what the tuner's cost needs, nothing more)."""

    t_s: np.ndarray
    err_rad: np.ndarray  # (n, 2) reference minus inertial angle
    tau_cmd_nm: np.ndarray  # (n, 2)
    completed: bool
    end_stop_hits: int


def simulate(preset: Any, spec: Any, controller: str, seed: int = 0,
             diverge_error_rad: float = 1.0) -> Run:
    """The closed loop of hil.run.sim.run_offline (same plant, controller and tick order) kept
    in memory, stopped early when the error passes ``diverge_error_rad`` or goes NaN."""
    from hil.config import scenarios
    from hil.loop.closed_loop import ClosedLoop
    from hil.record.signals_file import INDEX
    from hil.run import factory

    ERR_AZ, ERR_EL = INDEX["err_az_rad"], INDEX["err_el_rad"]

    scenario = scenarios.build(spec, preset.dt_s)
    plant = factory.make_plant(preset, scenario, seed=seed)
    ctrl = factory.make_controller(preset, scenario, controller)
    ctrl.reset()
    dt = preset.dt_s
    loop = ClosedLoop(plant, ctrl, scenario.reference, dt)
    n = int(round(scenario.duration_s / dt))
    t_l: list[float] = []
    e_l: list[tuple[float, float]] = []
    u_l: list[tuple[float, float]] = []
    completed = True
    # the road scenarios start with the hull level (hil/config/scenarios/road.py rebases its
    # attitude), so the inertial angle error is the one hil.record.metrics scores
    for k in range(n):
        try:
            meas, tau = loop.control(k)
        except ControllerError:  # a non-finite torque: diverged
            completed = False
            break
        row = loop.record(k, meas, tau)
        e1, e2 = row[ERR_AZ], row[ERR_EL]
        t_l.append(k * dt)
        e_l.append((e1, e2))
        u_l.append((tau[0], tau[1]))
        if not (abs(e1) < diverge_error_rad and abs(e2) < diverge_error_rad) or not (
                math.isfinite(tau[0]) and math.isfinite(tau[1])):
            completed = False
            break
        loop.step(tau)
        if plant.end_stop_hits:
            completed = False
            break
    return Run(np.asarray(t_l), np.asarray(e_l).reshape(-1, 2), np.asarray(u_l).reshape(-1, 2),
               completed, plant.end_stop_hits)


def simulate_batch(preset: Any, spec: Any, controller: str, gains: Sequence[Gains],
                   seed: int = 0, diverge_error_rad: float = 1.0, kernel: str = "auto"
                   ) -> list[Run]:
    """:func:`simulate` of ``controller``'s C port for each of ``gains`` at once (one
    BatchPlant of the preset's plant, the scenario's hull shared, the plant seed ``seed``
    and its gyro noise for every run); one :class:`Run` per gains set, in order.
    ``kernel`` is BatchPlant's ("auto": C where it builds)."""
    from hil.config import scenarios
    from hil.config.mismatch import apply_mismatch
    from plant.batch import BatchPlant

    from .kit_law import KitBatchLaw
    from .loop import BatchClosedLoop, noise_free
    from .noise import GyroNoise

    n = len(gains)
    dt = preset.dt_s
    scenario = scenarios.build(spec, dt)
    params = apply_mismatch(preset.plant, preset.mismatch)  # factory.make_plant's truth
    plant = BatchPlant([noise_free(params)] * n, dt_s=dt, excitation=scenario.excitation,
                       kernel=kernel)
    law = KitBatchLaw(preset, scenario, controller, n, gains=list(gains))
    loop = BatchClosedLoop(plant, law, GyroNoise([params] * n, [seed] * n), dt)
    n_ticks = int(round(scenario.duration_s / dt))
    err = np.zeros((n_ticks, 2, n))
    tau = np.zeros((n_ticks, 2, n))
    length = np.full(n, n_ticks)  # ticks recorded per run
    hits = np.zeros(n, dtype=np.int64)  # end-stop hits when the run stopped
    live = np.ones(n, dtype=bool)
    sample = scenario.reference.sample
    d = diverge_error_rad
    with np.errstate(invalid="ignore", over="ignore"):
        for k in range(n_ticks):
            tau1, tau2 = loop.control(k)
            ref = sample(k * dt)
            e, u = err[k], tau[k]
            e[0] = ref[0] - plant.theta_az_rad
            e[1] = ref[1] - plant.theta_el_rad
            u[0], u[1] = tau1, tau2
            ok = (np.abs(e) < d).all(axis=0) & np.isfinite(u).all(axis=0)
            failed = law.failed
            if not live.all() or not ok.all() or failed.any():  # a run stops (rare)
                refused = live & failed  # the scalar loop's ControllerError: not recorded
                length[refused] = k
                hits[refused] = plant.end_stop_hits[refused]
                live &= ~refused
                out = live & ~ok
                length[out] = k + 1
                hits[out] = plant.end_stop_hits[out]
                live &= ok
                if not live.any():
                    break
                tau1[~live] = 0.0  # stopped runs: the safe state, no longer recorded
                tau2[~live] = 0.0
            plant.step(tau1, tau2)
            if plant.end_stop_hits.any():
                hit = live & (plant.end_stop_hits > 0)
                length[hit] = k + 1
                hits[hit] = plant.end_stop_hits[hit]
                live &= ~hit
                if not live.any():
                    break
    hits[live] = plant.end_stop_hits[live]
    t_s = np.arange(n_ticks) * dt
    return [Run(t_s[:length[i]].copy(), err[:length[i], :, i].copy(),
                tau[:length[i], :, i].copy(), bool(live[i]), int(hits[i])) for i in range(n)]
