"""Many road runs at once: one vectorised state array (plant.batch.BatchPlant).

Each run is a :class:`RunSpec` (road seed, parameter set); an *executor* is any callable
``executor(specs, settings, timings=None) -> list[RunResult]``. :func:`local_executor`
generates the runs' roads (:func:`plant.batch.road_hull_motions`, one per road seed) and
steps them all as one BatchPlant with per-plant excitation in this process. The seam is the
function signature and the settings are small (road class, speed, duration; no arrays), so
a Dask or Ray executor would split ``specs`` into chunks, call :func:`local_executor` on
each chunk on a worker (each worker generating its own roads) and concatenate the results
(nothing here imports either).

The closed loop is a vectorised PD holding zero relative angle (numpy, in this module):
no software controller of hil.controllers runs on arrays, and the figure is about the
plant. The one-by-one reference steps :class:`plant.Plant` with the same PD on floats, each
run on its own plant.road.hull_motion, on a subset of the specs, and is scaled to the whole
set (said in the output). Road generation is timed apart from the loops.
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
    """One road run: its road seed and the parameter set (already spread)."""

    seed: int
    params: Any  # plant.params.PlantParams


@dataclass(frozen=True)
class BatchSettings:
    dt_s: float
    n_ticks: int
    road_class: str = "E"
    speed_kmh: float = 30.0
    hull_duration_s: float | None = None  # default: the run plus two ticks

    def hull_s(self) -> float:
        d = self.hull_duration_s
        return (self.n_ticks + 2) * self.dt_s if d is None else d


@dataclass(frozen=True)
class RunResult:
    seed: int
    max_abs_theta_el_rad: float
    final_q_az_rad: float


Executor = Callable[..., list[RunResult]]  # (specs, settings, timings=None)


def local_executor(specs: Sequence[RunSpec], settings: BatchSettings,
                   timings: dict[str, float] | None = None) -> list[RunResult]:
    """All ``specs`` as one BatchPlant in this process, each on its own road (seed)."""
    from plant.batch import BatchPlant, road_hull_motions

    t0 = time.perf_counter()
    hulls = road_hull_motions(settings.road_class, settings.speed_kmh, settings.hull_s(),
                              settings.dt_s, [s.seed for s in specs])
    t1 = time.perf_counter()
    plant = BatchPlant([s.params for s in specs], dt_s=settings.dt_s, excitation=hulls,
                       seed=specs[0].seed if specs else 0)
    t2 = time.perf_counter()
    worst = np.zeros(plant.n)
    kp0, kp1, kd0, kd1 = -KP[0], -KP[1], -KD[0], -KD[1]
    for _ in range(settings.n_ticks):
        m = plant.measure()
        plant.step(kp0 * m.q_az_rad + kd0 * m.omega_az_rad_s,
                   kp1 * m.q_el_rad + kd1 * m.omega_el_rad_s)
        np.maximum(worst, np.abs(plant.theta_el_rad), out=worst)
    t3 = time.perf_counter()
    if timings is not None:
        timings.update(roads_s=t1 - t0, setup_s=t2 - t1, loop_s=t3 - t2)
    q_az = plant.truth().q_az_rad
    return [RunResult(s.seed, float(worst[i]), float(q_az[i])) for i, s in enumerate(specs)]


def one_by_one(specs: Sequence[RunSpec], settings: BatchSettings,
               timings: dict[str, float] | None = None) -> list[RunResult]:
    """The reference: each spec as its own scalar plant.Plant on its own road, same PD."""
    from plant import Plant
    from plant.road import hull_motion

    out = []
    roads = loop = 0.0
    for s in specs:
        t0 = time.perf_counter()
        hull = hull_motion(settings.road_class, settings.speed_kmh, settings.hull_s(),
                           settings.dt_s, s.seed)
        t1 = time.perf_counter()
        plant = Plant(s.params, dt_s=settings.dt_s, excitation=hull, seed=s.seed)
        worst = 0.0
        for _ in range(settings.n_ticks):
            m = plant.measure()
            plant.step(-KP[0] * m.q_az_rad - KD[0] * m.omega_az_rad_s,
                       -KP[1] * m.q_el_rad - KD[1] * m.omega_el_rad_s)
            worst = max(worst, abs(plant.truth().theta_el_rad))
        out.append(RunResult(s.seed, worst, plant.truth().q_az_rad))
        roads += t1 - t0
        loop += time.perf_counter() - t1
    if timings is not None:
        timings.update(roads_s=roads, loop_s=loop)
    return out


def make_specs(n_runs: int, rel: float = 0.3, seed: int = 0) -> list[RunSpec]:
    from hil.config.preset import load_preset
    from plant.batch import spread_params

    base = load_preset("bench").plant
    return [RunSpec(seed + i, p) for i, p in enumerate(spread_params(base, n_runs, rel, seed))]


def measure_batch(n_runs: int = 1000, duration_s: float = 1.0, subset: int = 10,
                  repeats: int = 3, road_class: str = "E", speed_kmh: float = 30.0,
                  executor: Executor = local_executor) -> dict[str, Any]:
    """Plant-steps/s of ``n_runs`` road runs (each its own road seed and parameter draw)
    as one batch vs one by one (a subset, scaled). Road generation is timed separately and
    is not in the plant-steps/s figures."""
    dt_s = 1e-3
    n_ticks = int(round(duration_s / dt_s))
    specs = make_specs(n_runs)
    settings = BatchSettings(dt_s, n_ticks, road_class, speed_kmh)
    runs = []
    for _ in range(repeats):
        tm: dict[str, float] = {}
        t0 = time.perf_counter()
        results = executor(specs, settings, timings=tm)
        tm.setdefault("total_s", time.perf_counter() - t0)
        runs.append(tm)
    wall = statistics.median(r["loop_s"] for r in runs)
    roads = statistics.median(r["roads_s"] for r in runs)
    sub = specs[:subset]
    sub_runs = []
    for _ in range(repeats):
        tm = {}
        ref = one_by_one(sub, settings, timings=tm)
        sub_runs.append(tm)
    sub_wall = statistics.median(r["loop_s"] for r in sub_runs)
    sub_roads = statistics.median(r["roads_s"] for r in sub_runs)
    steps = n_runs * n_ticks
    batch_rate = steps / wall
    single_rate = len(sub) * n_ticks / sub_wall
    diff = max(abs(a.final_q_az_rad - b.final_q_az_rad)
               for a, b in zip(results[:len(ref)], ref, strict=True))
    return {
        "what": f"{n_runs} runs, each on its own ISO 8608 road {road_class} at "
                f"{speed_kmh:g} km/h (road seed = run seed, per-plant excitation), bench "
                f"plant with masses, friction and rotor inertias each x U[0.7, 1.3], "
                f"{duration_s:g} s at 1 kHz ({n_ticks} ticks), vectorised PD hold-zero loop; "
                f"BatchPlant (measure+PD+step+max|theta_el| per tick) vs plant.Plant one by "
                f"one (measure+PD+step+truth per tick) on the first {len(sub)} runs scaled to "
                f"{n_runs}; road generation timed apart (batched road_hull_motions vs "
                f"hull_motion per run); medians of {repeats}",
        "runs": n_runs,
        "ticks_per_run": n_ticks,
        "repeats": repeats,
        "executor": getattr(executor, "__name__", str(executor)),
        "per_plant_excitation": True,
        "batch_wall_s": wall,
        "batch_plant_steps_per_s": batch_rate,
        "batch_roads_s": roads,
        "one_by_one_subset": len(sub),
        "one_by_one_wall_s_subset": sub_wall,
        "one_by_one_wall_s_scaled": sub_wall * n_runs / len(sub),
        "one_by_one_roads_s_scaled": sub_roads * n_runs / len(sub),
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
