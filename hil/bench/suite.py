"""``hil bench``: performance and reliability figures of this machine, in one run.

    hil bench                    full run (~25 min): writes runs/bench-<time>/bench.json + .md
    hil bench --quick            smoke run (~3 min; CI runs pieces of it in a test)
    hil bench --write-benchmarks-md   also writes the repository's BENCHMARKS.md
    hil bench --reliability      only the reliability campaign
    hil bench --only offline,codec    chosen sections

Sections (hil/bench/, one module each): offline closed loop and the solve_ivp
comparison, batch (BatchPlant), codec, realtime loop (1 and 2 kHz, virtual and
udp_multicast) with the CAN bus load from its frames, lock-step throughput, and the
reliability campaign (fault matrix, fuzz, soak, bad configuration), and the memory of long
runs (a replay of a long file among them) with the bytes per second of each signals
format. Timings are medians over repeats; comparisons are ratios measured in the same
run. Nothing here is a test: the machine is shared, timing figures belong to this output
only.
"""

from __future__ import annotations

import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hil.record.jsonio import write_json

SECTIONS = ("offline", "batch", "codec", "dspkit", "realtime", "lockstep", "reliability",
            "memory")
REPO = Path(__file__).resolve().parents[2]


@dataclass(frozen=True)
class Sizes:
    """How long / how many, per section (full and --quick)."""

    offline_duration_s: float
    offline_repeats: int
    scipy_duration_s: float
    scipy_repeats: int
    batch_runs: int
    batch_duration_s: float
    batch_subset: int
    batch_repeats: int
    codec_repeats: int
    codec_number: int
    realtime_s: float
    lockstep_s: float
    fault_s: float
    fuzz_frames: int
    soak_s: float
    dspkit_ticks: int
    memory_sim_short_s: float
    memory_sim_long_s: float
    memory_loop_s: float
    memory_format_s: float
    # hil sweep (batch section): the executors on one campaign, then the scale campaigns
    sweep_cases: int = 2000
    sweep_duration_s: float = 2.0
    sweep_dask: bool = True  # off only in TINY: its LocalClusters are tested in tests/campaign
    scale_cases: int = 10_000  # 0: skip (and one fifth of it first, for the memory)
    scale_duration_s: float = 10.0
    # memory section: a replay of RUN s on a SHORT and a LONG file (hil.bench.replay_memory)
    memory_replay_run_s: float = 10.0
    memory_replay_short_file_s: float = 60.0
    memory_replay_long_file_s: float = 3600.0
    memory_replay_rate_hz: float = 1000.0


FULL = Sizes(10.0, 5, 10.0, 3, 1000, 2.0, 20, 3, 7, 20_000, 60.0, 10.0, 10.0, 100_000, 600.0,
             100_000, 60.0, 3600.0, 60.0, 60.0)
QUICK = Sizes(3.0, 3, 1.0, 1, 1000, 0.2, 5, 1, 3, 5_000, 10.0, 2.0, 2.0, 10_000, 60.0,
              20_000, 10.0, 100.0, 10.0, 10.0,
              sweep_cases=400, sweep_duration_s=0.5, scale_cases=0,
              memory_replay_run_s=2.0, memory_replay_long_file_s=600.0)
# the smallest sizes that still exercise every code path (tests/hil/test_bench.py)
TINY = Sizes(0.3, 1, 0.05, 1, 50, 0.02, 2, 1, 1, 200, 0.3, 0.2, 0.5, 900, 0.5,
             200, 0.2, 2.0, 0.3, 0.2,
             sweep_cases=8, sweep_duration_s=0.02, sweep_dask=False, scale_cases=10,
             scale_duration_s=0.02, memory_replay_run_s=0.2, memory_replay_short_file_s=1.0,
             memory_replay_long_file_s=3.0)


def run_sections(out: Path, sizes: Sizes, sections: tuple[str, ...],
                 log: Callable[[str], None] = print) -> dict[str, Any]:
    """Run the chosen sections; a section that fails records its error, the rest go on."""
    from hil.bench import machine

    out.mkdir(parents=True, exist_ok=True)
    result: dict[str, Any] = {"machine": machine.machine_info(), "sizes": sizes.__dict__,
                              "sections": list(sections)}
    t_start = time.perf_counter()
    for name in sections:
        log(f"hil bench: {name} ...")
        t0 = time.perf_counter()
        try:
            result[name] = _SECTION[name](out, sizes)
        except Exception as exc:  # noqa: BLE001 - one broken section must not lose the rest
            result[name] = {"error": f"{type(exc).__name__}: {exc}",
                            "traceback": traceback.format_exc()}
            log(f"hil bench: {name} failed: {type(exc).__name__}: {exc}")
        result[name]["section_wall_s"] = time.perf_counter() - t0
        write_json(out / "bench.json", result)  # partial results survive an interruption
    result["machine"]["load_average_at_end"] = machine.load_average()
    result["total_wall_s"] = time.perf_counter() - t_start
    write_json(out / "bench.json", result)
    return result


def _offline(out: Path, s: Sizes) -> dict[str, Any]:
    from hil.bench import offline

    loop, _ = offline.closed_loop(s.offline_duration_s, s.offline_repeats)
    compiled = offline.compiled_loop(s.offline_duration_s, s.offline_repeats)
    _, (preset, signals) = offline.closed_loop(s.scipy_duration_s, 1)
    return {"closed_loop": loop, "compiled": compiled,
            "vs_scipy": offline.vs_scipy(preset, signals, s.scipy_repeats)}


def _batch(out: Path, s: Sizes) -> dict[str, Any]:
    from hil.bench import batch, sweep

    sizes = (s.batch_runs, 10 * s.batch_runs)
    return {"road_runs": batch.measure_batch(s.batch_runs, s.batch_duration_s, s.batch_subset,
                                             s.batch_repeats),
            "bare_step_scaling": {
                "what": "BatchPlant.step alone (fixed torques, no controller, no measure), "
                        "plant-steps/s by batch size", "sizes": batch.batch_scaling(
                            sizes, max(10, int(200 * s.batch_duration_s)))},
            "closed_loop": batch.measure_closed_loop(s.batch_runs, s.batch_duration_s,
                                                     s.batch_subset, s.batch_repeats),
            "executors": sweep.executor_scaling(s.sweep_cases, s.sweep_duration_s,
                                                max(2, s.sweep_cases // 8), s.sweep_dask),
            "scale": (sweep.scale_campaign(s.scale_cases, s.scale_duration_s)
                      if s.scale_cases else {"skipped": "not in these sizes"})}


def _codec(out: Path, s: Sizes) -> dict[str, Any]:
    from hil.bench import codec

    return codec.measure(s.codec_repeats, s.codec_number)


def _dspkit(out: Path, s: Sizes) -> dict[str, Any]:
    from hil.bench import dspkit

    return dspkit.per_tick(s.dspkit_ticks, repeats=3 if s.dspkit_ticks >= 10_000 else 1)


def _realtime(out: Path, s: Sizes) -> dict[str, Any]:
    import importlib.util

    from hil.bench import realtime, scope_pair

    scope = (scope_pair.scope_pair(out, s.realtime_s) if importlib.util.find_spec("bokeh")
             else {"what": "the realtime run with the scope attached", "skipped":
                   "bokeh is not installed (pip install -e '.[scope]')"})
    return {**realtime.realtime_matrix(out, s.realtime_s),
            "rt_knobs": realtime.rt_knobs_pair(out, s.realtime_s),
            "status": realtime.status_pair(out, s.realtime_s), "scope": scope}


def _lockstep(out: Path, s: Sizes) -> dict[str, Any]:
    from hil.bench import realtime

    return realtime.lockstep(out, s.lockstep_s)


def _reliability(out: Path, s: Sizes) -> dict[str, Any]:
    from hil.bench import badconfig, reliability

    return {"fault_matrix": reliability.fault_matrix(out, s.fault_s),
            "fuzz": reliability.fuzz(out, s.fuzz_frames),
            "soak": reliability.soak(out, s.soak_s),
            "bad_config": badconfig.campaign()}


def _memory(out: Path, s: Sizes) -> dict[str, Any]:
    from hil.bench import memory, replay_memory

    return {**memory.measure(out, s.memory_sim_short_s, s.memory_sim_long_s, s.memory_loop_s,
                             s.memory_format_s),
            "replay": replay_memory.replay_rss(out, s.memory_replay_run_s,
                                               s.memory_replay_short_file_s,
                                               s.memory_replay_long_file_s,
                                               s.memory_replay_rate_hz)}


_SECTION: dict[str, Callable[[Path, Sizes], dict[str, Any]]] = {
    "offline": _offline, "batch": _batch, "codec": _codec, "dspkit": _dspkit,
    "realtime": _realtime, "lockstep": _lockstep, "reliability": _reliability,
    "memory": _memory,
}
