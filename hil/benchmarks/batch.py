"""Many road runs at once: one vectorised state array (plant.batch.BatchPlant).

Each run is a :class:`RunSpec` (seed, parameter factors); an *executor* is any callable
``executor(specs, settings) -> list[RunResult]``. :func:`local_executor` steps them all as
one BatchPlant in this process; the seam is the function signature, so a Dask or Ray
executor would split ``specs`` into chunks, call :func:`local_executor` on each chunk on a
worker and concatenate the results (nothing here imports either).

The closed loop is a vectorised PD holding zero relative angle (numpy, in this module):
no software controller of hil.controllers runs on arrays, and the figure is about the
plant. The one-by-one reference steps :class:`plant.Plant` with the same PD on floats, on a
subset of the specs, and is scaled to the whole set (said in the output).

Known limit of BatchPlant (plant/batch.py): all plants of a batch share one hull motion,
so "different seeds" change the gyro noise and the parameter draw, not the road.
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

KP = (2.0e5, 1.5e5)  # N·m/rad: bench PID proportional gains
KD = (6.0e4, 4.0e4)  # N·m·s/rad


@dataclass(frozen=True)
class RunSpec:
    """One road run: its seed and the parameter set (already spread)."""

    seed: int
    params: Any  # plant.params.PlantParams


@dataclass(frozen=True)
class BatchSettings:
    dt_s: float
    n_ticks: int
    excitation: Any  # plant.excitation.HullMotion shared by the batch


@dataclass(frozen=True)
class RunResult:
    seed: int
    max_abs_theta_el_rad: float
    final_q_az_rad: float


Executor = Callable[[Sequence[RunSpec], BatchSettings], list[RunResult]]


def local_executor(specs: Sequence[RunSpec], settings: BatchSettings) -> list[RunResult]:
    """All ``specs`` as one BatchPlant in this process."""
    from plant.batch import BatchPlant

    plant = BatchPlant([s.params for s in specs], dt_s=settings.dt_s,
                       excitation=settings.excitation, seed=specs[0].seed if specs else 0)
    worst = np.zeros(plant.n)
    for _ in range(settings.n_ticks):
        m = plant.measure()
        tau_az = -KP[0] * m.q_az_rad - KD[0] * m.omega_az_rad_s
        tau_el = -KP[1] * m.q_el_rad - KD[1] * m.omega_el_rad_s
        plant.step(tau_az, tau_el)
        np.maximum(worst, np.abs(plant.truth().theta_el_rad), out=worst)
    q_az = plant.truth().q_az_rad
    return [RunResult(s.seed, float(worst[i]), float(q_az[i])) for i, s in enumerate(specs)]


def one_by_one(specs: Sequence[RunSpec], settings: BatchSettings) -> list[RunResult]:
    """The reference: each spec as its own scalar plant.Plant, same PD on floats."""
    from plant import Plant

    out = []
    for s in specs:
        plant = Plant(s.params, dt_s=settings.dt_s, excitation=settings.excitation, seed=s.seed)
        worst = 0.0
        for _ in range(settings.n_ticks):
            m = plant.measure()
            plant.step(-KP[0] * m.q_az_rad - KD[0] * m.omega_az_rad_s,
                       -KP[1] * m.q_el_rad - KD[1] * m.omega_el_rad_s)
            worst = max(worst, abs(plant.truth().theta_el_rad))
        out.append(RunResult(s.seed, worst, plant.truth().q_az_rad))
    return out


def make_specs(n_runs: int, rel: float = 0.3, seed: int = 0) -> list[RunSpec]:
    from hil.config import load_preset
    from plant.batch import spread_params

    base = load_preset("bench").plant
    return [RunSpec(seed + i, p) for i, p in enumerate(spread_params(base, n_runs, rel, seed))]


def measure_batch(n_runs: int = 1000, duration_s: float = 1.0, subset: int = 10,
                  repeats: int = 3, road_class: str = "E", speed_kmh: float = 30.0,
                  executor: Executor = local_executor) -> dict[str, Any]:
    """Plant-steps/s of ``n_runs`` road runs as one batch vs one by one (scaled)."""
    from plant.road import hull_motion

    dt_s = 1e-3
    n_ticks = int(round(duration_s / dt_s))
    specs = make_specs(n_runs)
    hull = hull_motion(road_class, speed_kmh, duration_s + 2 * dt_s, dt_s, 1)
    settings = BatchSettings(dt_s, n_ticks, hull)
    walls = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        results = executor(specs, settings)
        walls.append(time.perf_counter() - t0)
    wall = statistics.median(walls)
    sub = specs[:subset]
    sub_walls = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        ref = one_by_one(sub, settings)
        sub_walls.append(time.perf_counter() - t0)
    sub_wall = statistics.median(sub_walls)
    steps = n_runs * n_ticks
    batch_rate = steps / wall
    single_rate = len(sub) * n_ticks / sub_wall
    diff = max(abs(a.final_q_az_rad - b.final_q_az_rad)
               for a, b in zip(results[:len(ref)], ref, strict=True))
    return {
        "what": f"{n_runs} runs, road {road_class} {speed_kmh:g} km/h (one shared hull motion), "
                f"bench plant with masses, friction and rotor inertias each x U[0.7, 1.3], "
                f"{duration_s:g} s at 1 kHz ({n_ticks} ticks), vectorised PD hold-zero loop; "
                f"BatchPlant (measure+PD+step+truth per tick) vs plant.Plant one by one on "
                f"the first {len(sub)} runs scaled to {n_runs}; median of {repeats}",
        "runs": n_runs,
        "ticks_per_run": n_ticks,
        "repeats": repeats,
        "executor": getattr(executor, "__name__", str(executor)),
        "batch_wall_s": wall,
        "batch_plant_steps_per_s": batch_rate,
        "one_by_one_subset": len(sub),
        "one_by_one_wall_s_subset": sub_wall,
        "one_by_one_wall_s_scaled": sub_wall * n_runs / len(sub),
        "one_by_one_plant_steps_per_s": single_rate,
        "speed_ratio_batch_over_one_by_one": batch_rate / single_rate,
        "target_plant_steps_per_s": 1e6,
        "target_met": batch_rate >= 1e6,
        "max_final_q_az_difference_rad": diff,
    }


def batch_scaling(sizes: Sequence[int] = (1000, 10000), n_ticks: int = 200) -> list[dict]:
    """Bare BatchPlant.step rate (fixed commands, no controller) for a few batch sizes."""
    from plant.batch import BatchPlant

    out = []
    for n in sizes:
        specs = make_specs(n)
        plant = BatchPlant([s.params for s in specs], dt_s=1e-3)
        t0 = time.perf_counter()
        for _ in range(n_ticks):
            plant.step(1000.0, 500.0)
        wall = time.perf_counter() - t0
        out.append({"runs": n, "ticks": n_ticks, "plant_steps_per_s": n * n_ticks / wall})
    return out


__all__ = ["BatchSettings", "Executor", "RunResult", "RunSpec", "batch_scaling",
           "local_executor", "measure_batch", "one_by_one"]
