"""A whole campaign: expand the spec, skip what is done, run the rest in chunks, write up.

:func:`run_sweep` plans the chunks (the cases that share a batch together, split into
nearly equal chunks of at most ``chunk_size``), sends them to an executor, appends each
chunk's rows to the journal as it returns, and when every case is done writes
results.csv / results.parquet, summary.md and the figures. Interrupted (Ctrl-C), it stops
the workers and leaves the journal as it is: ``hil sweep --resume DIR`` runs only the
cases that are not in it. :func:`estimate` is ``--dry-run``'s count and time.
"""

from __future__ import annotations

import dataclasses
import datetime
import functools
import json
import math
import shutil
import time
from collections import Counter, defaultdict
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from hil.config import scenarios
from hil.engine.executors import Executor
from hil.engine.runner import fallback_notes, group_key, run_chunk, scalar_fallback
from hil.errors import ConfigError
from plant.batch import native

from .cases import Case
from .progress import Progress
from .results import Journal, finalize
from .spec import SweepSpec, load_spec

__all__ = ["KERNELS", "SweepResult", "check_kernel", "estimate", "plan_chunks",
           "run_spec_file", "run_sweep", "spec_of_directory"]

SPEC_COPY = "spec.yaml"
KERNELS = ("auto", "c", "numpy")  # the batched engine's, as hil sweep --kernel offers them
META = "campaign.json"


def plan_chunks(cases: Sequence[Case], chunk_size: int) -> list[list[Case]]:
    """Chunks of at most ``chunk_size`` cases, each within one group (one batch each),
    nearly equal in size; groups in order of their first case. Within a group the road
    cases are taken road by road (class, speed), so a chunk generates few kinds of road
    (each costs a fixed ~0.5 s for 10 s runs besides ~4 ms per case)."""
    groups: dict[tuple[Any, ...], list[Case]] = defaultdict(list)
    for c in cases:
        groups[group_key(c)].append(c)
    out = []
    for members in groups.values():
        members.sort(key=lambda c: (*c.per_case_key(), c.index))
        size = _chunk_length(len(members), chunk_size)
        out += [members[i:i + size] for i in range(0, len(members), size)]
    return out


def _chunk_length(n: int, chunk_size: int) -> int:
    """The length of the nearly equal chunks of a group of ``n`` cases (the last may be
    shorter): as few chunks as ``chunk_size`` allows."""
    return math.ceil(n / math.ceil(n / chunk_size))


@dataclass
class SweepResult:
    """What a finished (or resumed) campaign did."""

    out_dir: Path
    cases: int
    skipped: int
    ran: int
    chunks: int
    wall_s: float
    compute_s: float
    files: list[str] = field(default_factory=list)
    note: str | None = None
    #: one line per controller without a C port (engine.fallback_notes)
    notes: list[str] = field(default_factory=list)


def spec_of_directory(out_dir: Path) -> SweepSpec:
    """The spec a campaign directory was started with (its copy)."""
    path = Path(out_dir) / SPEC_COPY
    if not path.is_file():
        raise ConfigError(f"{out_dir}: not a sweep directory (no {SPEC_COPY})")
    return load_spec(path)


def _start_directory(spec: SweepSpec, out_dir: Path, resume: bool) -> None:
    """Check ``out_dir`` is a fresh directory (or, resuming, this spec's) and copy the spec."""
    out_dir.mkdir(parents=True, exist_ok=True)
    copy = out_dir / SPEC_COPY
    if resume:
        if not copy.is_file():
            raise ConfigError(f"{out_dir}: nothing to resume (no {SPEC_COPY})")
        if copy.read_bytes() != spec.path.read_bytes():
            raise ConfigError(f"{out_dir}: was started with another spec ({copy}); resume "
                              "without SPEC, or start a new directory")
    elif Journal(out_dir).exists():
        raise ConfigError(f"{out_dir}: holds a campaign already; hil sweep --resume "
                          f"{out_dir} continues it")
    if not (copy.exists() and copy.resolve() == spec.path.resolve()):
        shutil.copyfile(spec.path, copy)


def check_kernel(kernel: str) -> None:
    """A batched-engine kernel this machine can run, before any worker starts (ConfigError
    naming the choice otherwise)."""
    if kernel not in KERNELS:
        raise ConfigError(f"kernel must be one of {', '.join(KERNELS)}, got {kernel!r}")
    why = native.unavailable_reason() if kernel == "c" else None
    if why is not None:
        raise ConfigError(f"kernel c: {why}; kernel auto or numpy runs without it")


def run_sweep(spec: SweepSpec, out_dir: Path, executor: Executor, *, resume: bool = False,
              engine: str | None = None, chunk_size: int | None = None,
              progress: Progress | None = None, figures: bool = True,
              on_chunk: Callable[[int, dict[str, Any]], None] | None = None,
              cases: Sequence[Case] | None = None, kernel: str = "auto") -> SweepResult:
    """Run (or resume) ``spec``'s campaign in ``out_dir`` on ``executor``.

    ``kernel`` is the batched engine's on every worker: "auto" (C where it builds, else
    numpy), "c" or "numpy" (plant.batch.native; the builds agree within 1e-9, to the bit
    only on one kind of CPU).

    ``cases`` are ``spec.cases()`` when the caller has expanded them already.
    ``on_chunk(i, result)`` is called after chunk ``i``'s rows are on disk (tests use it to
    interrupt or to kill a worker). Raises KeyboardInterrupt through, after the workers
    are stopped and the journal closed.
    """
    out_dir = Path(out_dir)
    check_kernel(kernel)
    cases = list(cases) if cases is not None else spec.cases()
    _start_directory(spec, out_dir, resume)
    journal = Journal(out_dir)
    done = journal.done()
    todo = [c for c in cases if c.key not in done]
    chunks = plan_chunks(todo, chunk_size or spec.chunk_size)
    engine = engine or spec.engine
    meta = {"sweep": spec.name, "spec": str(spec.path), "spec_digest": spec.digest,
            "cases": len(cases), "engine": engine, "executor": executor.describe(),
            "kernel": kernel,  # asked for; and what "auto" runs on this machine:
            "kernel_here": native.describe(),
            "chunk_size": chunk_size or spec.chunk_size,
            "started": datetime.datetime.now(datetime.timezone.utc).isoformat(
                timespec="seconds"), "resumed_with_done": len(cases) - len(todo)}
    notes = fallback_notes(scalar_fallback(cases, engine))
    if notes:  # said once: here, in summary.md and on the console (hil sweep)
        meta["notes"] = notes
    (out_dir / META).write_text(json.dumps(meta, indent=2) + "\n", encoding="utf-8")
    prog = progress or Progress(len(cases), len(cases) - len(todo))
    t0 = time.perf_counter()
    compute = 0.0
    try:
        fn = functools.partial(run_chunk, engine=engine, kernel=kernel)
        for i, result in executor.as_completed(fn, chunks):
            journal.append(result["rows"])
            compute += result["compute_s"]
            prog.update(result["cases"])
            if on_chunk is not None:
                on_chunk(i, result)
    finally:
        journal.close()
        prog.finish()
    wall = time.perf_counter() - t0
    written = finalize(out_dir, [c.key for c in cases])
    res = SweepResult(out_dir, len(cases), len(cases) - len(todo), len(todo), len(chunks),
                      wall, compute, list(written["files"]), written["note"], notes)
    if written["missing"]:  # pragma: no cover - every chunk returned its rows
        raise RuntimeError(f"{written['missing']} cases have no result in {out_dir}")
    from .summary import write_summary

    res.files += write_summary(spec, cases, out_dir, figures=figures,
                               timing={"wall_s": wall, "compute_s": compute,
                                       "ran": len(todo), "chunks": len(chunks),
                                       "executor": executor.describe()}, notes=notes)
    return res


def run_spec_file(path: str | Path, out_dir: Path, *, workers: int | None = None,
                  figures: bool = True, progress: Progress | None = None) -> SweepResult:
    """A committed campaign file run start to finish on this machine's cores (what a
    caller such as ``hil reproduce`` needs: the rows are then in ``out_dir``/results.csv)."""
    from hil.engine.executors import LocalExecutor

    with LocalExecutor(workers) as ex:
        return run_sweep(load_spec(path), Path(out_dir), ex, figures=figures,
                         progress=progress)


def estimate(spec: SweepSpec, workers: int, calibrate_ticks: int = 60,
             kernel: str = "auto") -> dict[str, Any]:
    """The dry run: how many cases, chunks and plant-steps, and about how long.

    The loop's rate is measured here, for each controller, on one chunk-sized batch of the
    spec's first case of that controller for ``calibrate_ticks`` ticks (roads: their
    generation for one chunk, timed apart and scaled by the run length).

    The cases are counted one at a time, not held: a dry run of a large campaign keeps only
    counters and one case per controller (and per controller build).
    """
    steps: Counter[str] = Counter()
    by_controller: Counter[str] = Counter()
    per_group: Counter[tuple[Any, ...]] = Counter()
    first: dict[str, Case] = {}
    builds: dict[tuple[str, float, str], Case] = {}
    roads = 0
    first_road: Case | None = None
    fallback: Counter[str] = Counter()
    for c in spec.iter_cases():
        steps[c.controller] += c.ticks
        by_controller[c.controller] += 1
        fallback.update(scalar_fallback((c,), spec.engine))
        per_group[group_key(c)] += 1
        first.setdefault(c.controller, c)
        builds.setdefault((c.preset, c.rate_hz, c.controller), c)
        if scenarios.kind(c.scenario).per_case_hull:
            roads += 1
            first_road = first_road or c
    spec.check_controllers(builds.values())
    n_chunks = sum(math.ceil(n / _chunk_length(n, spec.chunk_size)) for n in per_group.values())
    seconds = 0.0
    rates = {}
    for name, c in first.items():
        n = min(spec.chunk_size, by_controller[name])
        probe = [dataclasses.replace(c, index=i, seed=c.seed + i,
                                     duration_s=calibrate_ticks / c.rate_hz,
                                     scenario=scenarios.DEFAULT
                                     if scenarios.kind(c.scenario).per_case_hull
                                     else c.scenario)
                 for i in range(n)]
        t0 = time.perf_counter()
        run_chunk(probe, spec.engine, kernel)
        rate = n * calibrate_ticks / (time.perf_counter() - t0)
        rates[name] = rate
        seconds += steps[name] / rate
    road_s = 0.0
    if first_road is not None:
        from hil.engine.runner import case_hulls

        c = first_road
        n = min(spec.chunk_size, roads)
        probe_s = min(c.duration_s, 1.0)
        t0 = time.perf_counter()
        case_hulls([dataclasses.replace(c, seed=i) for i in range(n)], 1.0 / c.rate_hz,
                   probe_s)
        road_s = (time.perf_counter() - t0) / n * (c.duration_s / probe_s) * roads
    parallel = max(1, min(workers, n_chunks))
    return {"cases": sum(by_controller.values()), "chunks": n_chunks,
            "plant_steps": sum(steps.values()), "by_controller": dict(by_controller),
            "rates_plant_steps_per_s": rates, "loop_s": seconds, "roads_s": road_s,
            "estimated_s": (seconds + road_s) / parallel, "workers": workers,
            "notes": fallback_notes(dict(fallback))}
