"""Many road runs at once: one vectorised state array (plant.batch.BatchPlant).

Two figures. :func:`measure_batch` is the plant's: BatchPlant under a vectorised PD (below).
:func:`measure_closed_loop` is the campaign engine's (``hil sweep``): the real controllers'
C ports (the DSP kit's laws, hil/engine/kit_law.py) driving BatchPlant with per-run roads,
parameters and gyro noise, against the scalar path (``hil sim``'s loop) on a subset of the
same cases, per controller; then the same runs split over every core by the local executor.

Each run is a :class:`RunSpec` (road seed, parameter set); an *executor* is any callable
``executor(specs, settings, timings=None) -> list[RunResult]``. :func:`local_executor`
generates the runs' roads (:func:`plant.batch.road_hull_motions`, one per road seed) and
steps them all as one BatchPlant with per-plant excitation in this process. (Campaigns of
real cases go out in chunks through hil.engine.executors: hil/bench/sweep.py.)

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


def batch_scaling(sizes: Sequence[int] = (1000, 10000), n_ticks: int = 200,
                  kernels: Sequence[str] = ("numpy", "c")) -> list[dict]:
    """Bare BatchPlant.step rate (fixed commands, no controller) for a few batch sizes, per
    kernel (plant.batch.KERNELS; "c" is skipped where it does not build)."""
    from plant.batch import BatchPlant, native

    out = []
    for kernel in kernels:
        if kernel != "numpy" and not native.native_available():
            continue
        for n in sizes:
            specs = make_specs(n)
            plant = BatchPlant([s.params for s in specs], dt_s=1e-3, kernel=kernel)
            t0 = time.perf_counter()
            for _ in range(n_ticks):
                plant.step(1000.0, 500.0)
            wall = time.perf_counter() - t0
            out.append({"runs": n, "ticks": n_ticks, "kernel": kernel_label(plant),
                        "plant_steps_per_s": n * n_ticks / wall})
    return out


def kernel_label(plant: Any) -> str:
    """"numpy", or "c, N lanes" for BatchPlant's C kernel."""
    nat = getattr(plant, "_native", None)
    return "numpy" if nat is None else f"c, {nat.lanes} lane{'s' if nat.lanes > 1 else ''}"


def closed_loop_cases(controller: str, n_runs: int, duration_s: float, seed: int = 0,
                      rel: float = 0.3) -> list[Any]:
    """``n_runs`` sweep cases: road E at 30 km/h, road and noise seed = run seed, the plant's
    inertia and friction each x U[1 - rel, 1 + rel] (hil.config.mismatch)."""
    from hil.campaign.sweep.cases import case_from_factors

    rng = np.random.default_rng(seed)
    return [case_from_factors(i, {
        "controller": controller, "scenario": "road", "road_class": "E", "speed_kmh": 30.0,
        "seed": seed + i, "duration_s": duration_s,
        "mismatch.inertia": float(rng.uniform(1 - rel, 1 + rel)),
        "mismatch.friction": float(rng.uniform(1 - rel, 1 + rel))}) for i in range(n_runs)]


def measure_closed_loop(n_runs: int = 1000, duration_s: float = 2.0, subset: int = 5,
                        repeats: int = 3, controllers: Sequence[str] | None = None,
                        workers: int | None = None) -> dict[str, Any]:
    """Plant-steps/s of the batched closed loop per controller, and the scalar path's.

    Per controller: ``n_runs`` cases as one batch in this process (the loop alone: roads
    and set-up timed apart), median of ``repeats``, on the engine's kernels (the C plant
    where it builds) and on the numpy plant (the law is the kit's C on both); the first
    ``subset`` cases through the scalar reference (hil.engine.runner.scalar_run:
    plant.Plant, the scalar
    controller, hil.loop.closed_loop's tick with its signals row, hil.record.metrics), the
    loop alone; the largest relative difference of their μθ. Then the ``n_runs`` cases in
    ``workers`` chunks on the local executor (all cores): the sum of the concurrent loops'
    rates and the end-to-end rate (roads, set-up and the pool included).
    """
    from hil.controllers import registry
    from hil.engine.executors import LocalExecutor, cores
    from hil.engine.runner import run_chunk, run_group, scalar_run
    from plant.batch import native

    names = tuple(controllers or (n for n in registry.NAMES if registry.REGISTRY[n].batched))
    workers = workers or cores()
    out: dict[str, Any] = {"runs": n_runs, "duration_s": duration_s, "subset": subset,
                           "repeats": repeats, "workers": workers, "controllers": {}}
    for name in names:
        cases = closed_loop_cases(name, n_runs, duration_s)
        ticks = cases[0].ticks
        runs = []
        rows: list[dict[str, Any]] = []
        for _ in range(repeats):
            tm: dict[str, float] = {}
            rows = run_group(cases, tm)
            runs.append(tm)
        loop_s = statistics.median(r["loop_s"] for r in runs)
        numpy_runs = []
        for _ in range(repeats):
            tm = {}
            run_group(cases, tm, kernel="numpy")
            numpy_runs.append(tm["loop_s"])
        numpy_loop_s = statistics.median(numpy_runs)
        sub = []
        diff = 0.0
        for case, row in zip(cases[:subset], rows, strict=False):
            tm = {}
            ref, _ = scalar_run(case, tm)
            sub.append(tm)
            for key in ("az.mean_abs_error_rad", "el.mean_abs_error_rad"):
                diff = max(diff, abs(row[key] - ref[key]) / abs(ref[key]))
        scalar_loop_s = sum(r["loop_s"] for r in sub)
        batch_rate = n_runs * ticks / loop_s
        scalar_rate = len(sub) * ticks / scalar_loop_s
        per = -(-n_runs // workers)
        chunks = [cases[i:i + per] for i in range(0, n_runs, per)]
        t0 = time.perf_counter()
        with LocalExecutor(workers) as ex:
            parts = [r for _, r in ex.as_completed(run_chunk, chunks)]
        wall = time.perf_counter() - t0
        out["controllers"][name] = {
            "ticks_per_run": ticks,
            "batch_loop_s": loop_s,
            "batch_roads_s": statistics.median(r["roads_s"] for r in runs),
            "batch_setup_s": statistics.median(r["setup_s"] for r in runs),
            "batch_plant_steps_per_s": batch_rate,
            "kernel": native.describe(),
            "numpy_kernel_plant_steps_per_s": n_runs * ticks / numpy_loop_s,
            "scalar_plant_steps_per_s": scalar_rate,
            "ratio_batch_over_scalar": batch_rate / scalar_rate,
            "max_rel_mu_difference_vs_scalar": diff,
            "all_cores_chunks": len(chunks),
            "all_cores_loop_plant_steps_per_s": sum(p["plant_steps"] / p["loop_s"]
                                                    for p in parts),
            "all_cores_end_to_end_plant_steps_per_s": n_runs * ticks / wall,
            "all_cores_wall_s": wall,
        }
    met = {}
    for name in ("smc_rbf", "smc_rbf_paper"):  # both SMC-RBF variants
        rbf = out["controllers"].get(name)
        if rbf is not None:
            best = max(rbf["batch_plant_steps_per_s"], rbf["all_cores_loop_plant_steps_per_s"])
            met[name] = best >= 3e6
    if met:
        out["target_plant_steps_per_s"] = 3e6
        out["targets_met"] = met
        out["target_met"] = all(met.values())
    return out


__all__ = ["BatchSettings", "Executor", "RunResult", "RunSpec", "batch_scaling",
           "closed_loop_cases", "kernel_label", "local_executor", "measure_batch",
           "measure_closed_loop",
           "one_by_one"]
