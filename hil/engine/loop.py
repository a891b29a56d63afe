"""The closed-loop tick of hil/loop/closed_loop.py for N runs: BatchPlant + a batched controller.

Tick k, for every run at once, in :class:`hil.loop.closed_loop.ClosedLoop`'s order:

1. measure (BatchPlant: quantised encoders, noise-free gyros) and add each run's own gyro
   noise (:class:`.noise.GyroNoise`, the scalar Plant's numbers); with ``quantize_wire``
   round as the frames do (:mod:`.wire`);
2. the controller's update; with ``quantize_wire`` saturate and round the command;
3. score tick k from the plant's truth before the step (:mod:`.metrics`: the
   inertial angles and the applied torques, read without building the whole truth);
4. one BatchPlant step with that torque.

:func:`run_batch` runs it to the end and returns one result dict per run: the metrics of
``summary.json`` per axis and the plant's and controller's counters.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from hil.config.scenarios import Scenario
from plant.batch import BatchPlant, HullMotionBatch
from plant.params import PlantParams

from . import wire
from .kit_law import KitBatchLaw
from .metrics import AT_LIMIT_RTOL, AxisAccumulator
from .noise import GyroNoise

__all__ = ["BatchClosedLoop", "noise_free", "run_batch"]


def noise_free(params: PlantParams) -> PlantParams:
    """``params`` with ideal gyros (no bias, no noise): BatchPlant's half of the sensors."""
    r = dataclasses.replace
    s = params.sensors
    if not (s.az.gyro_bias_rad_s or s.az.gyro_noise_std_rad_s or s.el.gyro_bias_rad_s
            or s.el.gyro_noise_std_rad_s):
        return params
    return r(params, sensors=r(s, az=r(s.az, gyro_bias_rad_s=0.0, gyro_noise_std_rad_s=0.0),
                               el=r(s.el, gyro_bias_rad_s=0.0, gyro_noise_std_rad_s=0.0)))


class BatchClosedLoop:
    """Plants, gyro noise and a batched controller of N runs, stepped together."""

    def __init__(self, plant: BatchPlant, controller: KitBatchLaw, noise: GyroNoise,
                 dt_s: float, *, quantize_wire: bool = False) -> None:
        if not plant.n == controller.n == noise.n:
            raise ValueError(f"batch sizes differ: plant {plant.n}, controller "
                             f"{controller.n}, noise {noise.n}")
        self.plant = plant
        self.controller = controller
        self.noise = noise
        self.dt_s = dt_s
        self.quantize_wire = quantize_wire
        self.clipped = np.zeros(plant.n, dtype=np.int64)  # commands clipped to the wire

    def control(self, k: int) -> tuple[np.ndarray, np.ndarray]:
        """Measure and compute the commands of tick k."""
        m = self.plant.measure()
        n_az, n_el = self.noise.at(k)
        q1, q2 = m.q_az_rad, m.q_el_rad
        om1, om2 = m.omega_az_rad_s + n_az, m.omega_el_rad_s + n_el
        if self.quantize_wire:
            q1, q2, om1, om2 = wire.through_wire(q1, q2, om1, om2)
        tau1, tau2 = self.controller.update(k * self.dt_s, q1, q2, om1, om2)
        if self.quantize_wire:
            tau1, tau2, clipped = wire.command_through_wire(tau1, tau2)
            self.clipped += clipped
        return tau1, tau2


def run_batch(params: Sequence[PlantParams], seeds: Sequence[int], scenario: Scenario,
              hull: HullMotionBatch | None, controller: KitBatchLaw, dt_s: float,
              quantize_wire: bool = False, timings: dict[str, float] | None = None,
              kernel: str = "auto") -> list[dict[str, Any]]:
    """Run every member of the batch for ``scenario.duration_s``; one result dict each.

    ``params`` and ``seeds`` are the runs' plants and plant seeds (as ``plant.Plant``
    takes them), ``hull`` their excitation (one per run) or None for the scenario's own
    (shared by all: a still hull, or a replayed file). ``timings`` (when given) receives
    ``setup_s`` and ``loop_s``, s.
    """
    t0 = time.perf_counter()
    n = len(params)
    excitation: Any = hull if hull is not None else scenario.excitation
    plant = BatchPlant([noise_free(p) for p in params], dt_s=dt_s, excitation=excitation,
                       kernel=kernel)
    controller.reset()
    loop = BatchClosedLoop(plant, controller, GyroNoise(params, seeds), dt_s,
                           quantize_wire=quantize_wire)
    sample = scenario.reference.sample
    steps = scenario.step_rad or (None, None)
    acc = [AxisAccumulator(n, dt_s, scenario.window_s, scenario.step_time_s, steps[i])
           for i in range(2)]
    n_ticks = int(round(scenario.duration_s / dt_s))
    lim = controller.tau_max_nm or (math.inf, math.inf)
    thr1, thr2 = (x * (1 - AT_LIMIT_RTOL) for x in lim)  # engine.time_at_limit_s's test
    at1 = np.zeros(n, dtype=np.int64)
    at2 = np.zeros(n, dtype=np.int64)
    t1 = time.perf_counter()
    with np.errstate(invalid="ignore", over="ignore"):
        for k in range(n_ticks):
            tau1, tau2 = loop.control(k)
            at1 += np.abs(tau1) >= thr1
            at2 += np.abs(tau2) >= thr2
            ref = sample(k * dt_s)
            applied = plant.applied_torques()  # the truth's τ, without the rest of truth()
            acc[0].add(k, ref[0] - plant.theta_az_rad, applied[0], tau1)
            acc[1].add(k, ref[1] - plant.theta_el_rad, applied[1], tau2)
            plant.step(tau1, tau2)
    if timings is not None:
        timings.update(setup_s=t1 - t0, loop_s=time.perf_counter() - t1)
    per_axis = [a.result() for a in acc]
    failed = controller.failed
    out = []
    for i in range(n):
        row: dict[str, Any] = {}
        for axis, res in zip(("az", "el"), per_axis, strict=True):
            row.update({f"{axis}.{name}": vals[i] for name, vals in res.items()})
        row.update({
            "saturated_time_az_s": int(plant.saturations_az[i]) * dt_s,
            "saturated_time_el_s": int(plant.saturations_el[i]) * dt_s,
            "at_limit_az_s": float(int(at1[i]) * dt_s),
            "at_limit_el_s": float(int(at2[i]) * dt_s),
            "end_stop_hits": int(plant.end_stop_hits[i]),
            "controller_clipped_ticks": int(controller.saturation_count[i]),
            "wire_clipped_commands": int(loop.clipped[i]),
            "safe_state_entries": int(failed[i]),
            "ended": "controller_failed" if failed[i] else (
                "diverged" if row["az.diverged"] or row["el.diverged"] else "completed"),
        })
        out.append(row)
    return out

