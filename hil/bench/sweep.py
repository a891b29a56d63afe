"""Campaigns at scale (``hil sweep``): executors compared, and a 10 000-case campaign.

- :func:`executor_scaling`: one campaign of ``n_cases`` road cases on 1 and on 2 workers,
  with the local pool and (if dask[distributed] is installed) a Dask LocalCluster; the
  ratio of the wall times (the cluster's start excluded) and the per-chunk overhead,
  ``(wall × workers − Σ chunk compute) / chunks``; beside them what the machine could give
  (:func:`parallel_capacity`: two processes of pure Python against one), since on a
  shared machine the second core is not always free.
- :func:`scale_campaign`: ``hil sweep`` as a child process on campaigns of two sizes (the
  second five times the first), 10 s runs: wall time, the largest process's peak RSS
  (``wait4``) and the whole process tree's peak RSS, sampled. Memory must not grow with
  the number of cases: results stream to disk, signals are never kept.
"""

from __future__ import annotations

import os
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["executor_scaling", "scale_campaign", "sweep_spec_text"]

REPO = Path(__file__).resolve().parents[2]


def sweep_spec_text(name: str, n_cases: int, duration_s: float, chunk_size: int = 500,
                    mixed: bool = False) -> str:
    """A campaign file: road cases with random plants and seeds (``mixed``: the four
    controllers on roads D/E at 20/30 km/h, n_cases / 16 draws each, else SMC-RBF on road
    E at 30 km/h)."""
    if mixed:
        grid = ("grid:\n  controller: [smc_rbf, smc, pid, smc_rbf_paper]\n"
                "  road_class: [D, E]\n  speed_kmh: [20, 30]\n")
        n = -(-n_cases // 16)
        fixed = f"fixed: {{scenario: road, duration_s: {duration_s}}}\n"
    else:
        grid = ""
        n = n_cases
        fixed = (f"fixed: {{controller: smc_rbf, scenario: road, road_class: E, "
                 f"speed_kmh: 30, duration_s: {duration_s}}}\n")
    return (f"sweep: {name}\nchunk_size: {chunk_size}\n{fixed}{grid}"
            f"sample:\n  n: {n}\n  seed: 4\n  factors:\n"
            "    seed: {integers: [0, 1000000]}\n"
            "    mismatch.inertia: {uniform: [0.8, 1.2]}\n"
            "    mismatch.friction: {loguniform: [0.5, 2.0]}\n"
            "    gyro_noise_scale: {choice: [1, 2]}\n")


def _spin(n: int) -> float:
    t0 = time.perf_counter()
    x = 0
    for i in range(n):
        x += i * i
    return time.perf_counter() - t0


def parallel_capacity(n: int = 5_000_000) -> float:
    """How much faster 2 processes get through 2 equal pure-Python loops than 1 process
    (2.0 on two free cores): what this machine had to give while the executors ran."""
    import multiprocessing

    alone = _spin(n)
    ctx = multiprocessing.get_context("fork" if "fork" in
                                      multiprocessing.get_all_start_methods() else "spawn")
    t0 = time.perf_counter()
    with ctx.Pool(2) as pool:
        pool.map(_spin, [n, n])
    return 2.0 * alone / (time.perf_counter() - t0)


def _warm(_: Any) -> int:
    """A worker's start, done before the timing: the engine's imports and its C kernels
    loaded (what the first chunk on each worker would pay), then a short wait so that every
    worker takes one of these. Returns the worker's pid."""
    from hil.engine import noise, runner  # noqa: F401
    from plant.batch import native

    native.native_available()
    noise.box_muller(np.zeros((1, 2)) + 0.5)
    time.sleep(0.5)
    return os.getpid()


def executor_scaling(n_cases: int = 2000, duration_s: float = 2.0, chunk_size: int = 250,
                     dask: bool = True) -> dict[str, Any]:
    """Wall time of one campaign on 1 and 2 workers, local pool and (``dask``) Dask, each
    executor started and its workers warmed (:func:`_warm`) before the campaign is timed:
    the figure is the steady-state scaling, the per-chunk overhead what each chunk costs
    beyond its compute."""
    import io

    from hil.campaign.sweep.campaign import run_sweep
    from hil.campaign.sweep.progress import Progress
    from hil.campaign.sweep.spec import load_spec
    from hil.engine.executors import DaskExecutor, LocalExecutor

    out: dict[str, Any] = {"cases": n_cases, "duration_s": duration_s,
                           "chunk_size": chunk_size, "runs": {}}
    kinds: tuple[str, ...] = ("local",)
    if not dask:
        out["dask_skipped"] = "not in these sizes"
    else:
        try:
            import distributed  # noqa: F401

            kinds = ("local", "dask")
        except ImportError:
            out["dask_skipped"] = ("dask[distributed] is not installed "
                                   "(pip install -e '.[cluster]')")
    spin = max(200_000, 2500 * n_cases)
    out["_capacity_before"] = parallel_capacity(spin)
    with tempfile.TemporaryDirectory(prefix="bench-sweep-") as tmp:
        path = Path(tmp) / "scaling.yaml"
        path.write_text(sweep_spec_text("scaling", n_cases, duration_s, chunk_size),
                        encoding="utf-8")
        spec = load_spec(path)
        for kind in kinds:
            for workers in (1, 2):
                ex = LocalExecutor(workers) if kind == "local" else DaskExecutor(
                    workers=workers)
                with ex:
                    warmed = {pid for _, pid in ex.as_completed(_warm, list(range(workers)))}
                    res = run_sweep(spec, Path(tmp) / f"{kind}-{workers}", ex, figures=False,
                                    progress=Progress(n_cases, stream=io.StringIO(),
                                                      tty=False))
                out["runs"][f"{kind}-{workers}"] = {
                    "executor": ex.describe(), "workers": workers, "warmed": len(warmed),
                    "chunks": res.chunks,
                    "wall_s": res.wall_s, "compute_s": res.compute_s,
                    "overhead_per_chunk_s": (res.wall_s * workers - res.compute_s)
                    / res.chunks}
    cap = [out.pop("_capacity_before"), parallel_capacity(spin)]
    out["machine_parallel_capacity"] = cap  # before and after the runs
    for kind in kinds:
        one, two = out["runs"][f"{kind}-1"], out["runs"][f"{kind}-2"]
        out[f"{kind}_speedup_2_over_1"] = one["wall_s"] / two["wall_s"]
    if "dask" in kinds:
        out["target_speedup"] = 1.7
        out["target_met"] = out["dask_speedup_2_over_1"] >= 1.7
    return out


def _tree_rss_kib(root: int) -> int:
    """Sum of VmRSS of ``root`` and its descendants now, KiB."""
    children: dict[int, list[int]] = {}
    for d in os.listdir("/proc"):
        if not d.isdigit():
            continue
        try:
            with open(f"/proc/{d}/stat", encoding="utf-8") as fh:
                ppid = int(fh.read().rsplit(")", 1)[1].split()[1])
        except (OSError, IndexError, ValueError):
            continue
        children.setdefault(ppid, []).append(int(d))
    total, todo = 0, [root]
    while todo:
        pid = todo.pop()
        todo += children.get(pid, [])
        try:
            with open(f"/proc/{pid}/status", encoding="utf-8") as fh:
                for line in fh:
                    if line.startswith("VmRSS:"):
                        total += int(line.split()[1])
        except OSError:
            continue
    return total


def _run_measured(args: list[str], timeout_s: float, log_dir: Path) -> dict[str, Any]:
    """Run ``args``: wall time, exit code, the peak RSS of its largest process (its
    ``ru_maxrss``: the run or any descendant it reaped, as the pool's workers;
    hil.bench.memory.MeasuredChild) and of the whole tree."""
    from hil.bench.memory import MeasuredChild

    peak = [0]
    done = threading.Event()
    out_path, err_path = log_dir / "stdout.txt", log_dir / "stderr.txt"
    t0 = time.perf_counter()
    with open(out_path, "w") as fo, open(err_path, "w") as fe:
        child = MeasuredChild(args, stdout=fo, stderr=fe, cwd=REPO)

    def sample() -> None:
        while not done.wait(0.25):
            peak[0] = max(peak[0], _tree_rss_kib(child.pid))

    timer = threading.Timer(timeout_s, child.kill)
    th = threading.Thread(target=sample, daemon=True)
    timer.start()
    th.start()
    try:
        code, rss = child.wait()
    finally:
        done.set()
        timer.cancel()
        th.join()
    wall = time.perf_counter() - t0
    err = err_path.read_text(encoding="utf-8", errors="replace")
    return {"exit_code": code, "wall_s": wall, "peak_tree_rss_kib": peak[0],
            "max_process_rss_kib": rss,
            "stdout_tail": out_path.read_text(encoding="utf-8")[-600:],
            "stderr_tail": err[-600:] if code else ""}


def scale_campaign(n_cases: int = 10_000, duration_s: float = 10.0, workers: int | None = None,
                   timeout_s: float = 3600.0) -> dict[str, Any]:
    """``hil sweep`` on n_cases / 5 and n_cases cases: wall time and peak memory."""
    from hil.campaign.sweep.spec import load_spec
    from hil.engine.executors import cores

    workers = workers or cores()
    # chunks of one size in both campaigns (a controller's cases in 2 chunks in the small
    # one, 10 in the large one), so the comparison is of the number of cases alone
    per_controller_small = 4 * -(-max(12, n_cases // 5) // 12)
    chunk = -(-per_controller_small // 2)
    out: dict[str, Any] = {"duration_s": duration_s, "workers": workers, "chunk_size": chunk,
                           "campaigns": []}
    with tempfile.TemporaryDirectory(prefix="bench-scale-") as tmp:
        for n in (max(12, n_cases // 5), n_cases):
            path = Path(tmp) / f"scale-{n}.yaml"
            path.write_text(sweep_spec_text(f"scale-{n}", n, duration_s, chunk, mixed=True),
                            encoding="utf-8")
            spec = load_spec(path)
            cases = spec.cases()
            steps = sum(c.ticks for c in cases)
            args = [sys.executable, "-m", "hil", "sweep", str(path), "--out",
                    str(Path(tmp) / f"out-{n}"), "--workers", str(workers)]
            r = _run_measured(args, timeout_s, Path(tmp))
            out["campaigns"].append({"cases": len(cases), "plant_steps": steps, **r,
                                     "plant_steps_per_s": steps / r["wall_s"]})
    small, big = out["campaigns"]
    out["rss_ratio_big_over_small"] = (big["peak_tree_rss_kib"] / small["peak_tree_rss_kib"]
                                       if small["peak_tree_rss_kib"] else None)
    return out

