"""The cost of an FMU as the plant (issue 23 item 4), measured alone (not in ``hil bench``).

- :func:`tick_cost`: a realtime ``hil loop`` on the virtual bus (inline DSP, smc_rbf,
  bench preset, step) with our exported FMU as the plant (``--plant-fmu``). Every tick the
  plant is stepped through :class:`TimedPlant`, which times the FMU plant's step (set the
  torques, doStep, get the outputs: hil.fmi.plant_fmu) plus its ``measure`` and ``truth``,
  then steps a built-in :class:`plant.Plant` of the same preset with the same torque and
  times the same three calls: the two costs come from the same ticks of the same run, on
  the same loaded machine. The loop runs on the FMU plant; the built-in one is a shadow.
- :func:`memory`: peak RSS (hil.bench.memory.MeasuredChild) of ``hil sim --plant-fmu`` of
  a short and a long run (60 s and 600 s), each in its own process.

``python -m hil.bench.fmu [SECONDS] [SHORT_S LONG_S]`` prints both as JSON and the
BENCHMARKS.md lines (section 4, "An FMU as the plant").
"""

from __future__ import annotations

import json
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from hil.loop.timing import Histogram

TARGET_US = 50.0  # per tick at 1 kHz (issue 23)
TARGET_RATIO = 1.2  # peak RSS long / short (as hil.bench.memory's)


class TimedPlant:
    """The FMU plant the loop runs on, timed per tick, with a built-in shadow timed alike:
    on the wall clock (``perf_counter``, what the loop waits for, descheduling included)
    and on the thread's CPU clock (``thread_time``, the work alone, which a loaded machine
    does not inflate)."""

    def __init__(self, fmu_plant: Any, builtin: Any) -> None:
        self._fmu = fmu_plant
        self._builtin = builtin
        self.hist = {k: Histogram() for k in ("fmu_wall", "fmu_cpu", "builtin_wall",
                                               "builtin_cpu")}
        self.sums = dict.fromkeys(self.hist, 0.0)

    def __getattr__(self, name: str) -> Any:  # dt_s, measure, truth, counters: the FMU's
        return getattr(self._fmu, name)

    def _add(self, key: str, us: float) -> None:
        self.hist[key].add(us)
        self.sums[key] += us

    def step(self, tau_cmd_az_nm: float, tau_cmd_el_nm: float) -> None:
        wall, cpu = time.perf_counter, time.thread_time
        w0, c0 = wall(), cpu()
        self._fmu.step(tau_cmd_az_nm, tau_cmd_el_nm)
        self._fmu.measure()
        self._fmu.truth()
        w1, c1 = wall(), cpu()
        self._builtin.step(tau_cmd_az_nm, tau_cmd_el_nm)
        self._builtin.measure()
        self._builtin.truth()
        w2, c2 = wall(), cpu()
        self._add("fmu_wall", (w1 - w0) * 1e6)
        self._add("fmu_cpu", (c1 - c0) * 1e6)
        self._add("builtin_wall", (w2 - w1) * 1e6)
        self._add("builtin_cpu", (c2 - c1) * 1e6)


class _TimedSource:
    """An FmuSource whose plant is a :class:`TimedPlant` (hil.run.factory.make_plant)."""

    def __init__(self, src: Any, preset: Any, scenario: Any) -> None:
        self.src = src
        self.preset = preset
        self.scenario = scenario
        self.timed: TimedPlant | None = None

    def describe(self) -> dict[str, Any]:
        return self.src.describe()

    def plant(self, dt_s: float, excitation: Any) -> TimedPlant:
        from hil.run import factory

        self.timed = TimedPlant(self.src.plant(dt_s, excitation),
                                factory.make_plant(self.preset, self.scenario))
        return self.timed


def _export(where: Path, preset: Any, scenario: Any, fmi_version: str) -> Path:
    from hil.fmi.export import write_fmu
    from hil.fmi.model import export_model

    out = where / f"plant{fmi_version}.fmu"
    write_fmu(export_model(preset, scenario), out, fmi_version=fmi_version)
    return out


def _stats(h: Histogram, total_us: float) -> dict[str, Any]:
    return {"ticks": h.count, "mean_us": total_us / h.count if h.count else None,
            "p50_us": h.percentile(50), "p99_us": h.percentile(99),
            "p99_9_us": h.percentile(99.9), "max_us": h.max_value if h.count else None}


def tick_cost(seconds: float = 60.0, rate_hz: float = 1000.0,
              fmi_version: str = "2") -> dict[str, Any]:
    """Per-tick cost of the FMU plant and of the built-in one in one realtime run."""
    import dataclasses

    from hil.bench.machine import cpu_model, load_average
    from hil.config import scenarios
    from hil.config.bus_profile import load_bus_profile
    from hil.config.preset import load_preset
    from hil.fmi.plant_fmu import load_plant_fmu
    from hil.run import bridge

    preset = dataclasses.replace(load_preset("bench"), rate_hz=float(rate_hz))
    sc = scenarios.build(scenarios.ScenarioSpec(name="step", duration_s=seconds), preset.dt_s)
    load0 = load_average()
    with tempfile.TemporaryDirectory(prefix="hil-bench-fmu-") as d:
        fmu = _export(Path(d), preset, sc, fmi_version)
        timed = _TimedSource(load_plant_fmu(fmu, None, preset.dt_s), preset, sc)
        summary = bridge.run_loop(preset, sc, load_bus_profile("virtual"), "smc_rbf",
                                  Path(d) / "run", mode="realtime", plant_fmu=timed)
    p = timed.timed
    assert p is not None
    loop = summary["loop"]
    stats = {k: _stats(h, p.sums[k]) for k, h in p.hist.items()}
    fmu_cpu = stats["fmu_cpu"]["mean_us"]
    return {"seconds": seconds, "rate_hz": rate_hz, "fmi_version": fmi_version,
            "cpu": cpu_model(), "load_average_start_end": [load0, load_average()],
            **stats, "target_us": TARGET_US,
            "target_met": fmu_cpu is not None and fmu_cpu <= TARGET_US,
            "loop": {k: loop[k] for k in ("ticks", "overruns", "tick_work_us",
                                          "safe_state_entries", "fraction_on_time")},
            "ended": summary["ended"]}


def memory(short_s: float = 60.0, long_s: float = 600.0) -> dict[str, Any]:
    """Peak RSS of ``hil sim --plant-fmu`` (our bench FMU), a short and a long run."""
    from hil.bench.memory import run_child
    from hil.config import scenarios
    from hil.config.preset import load_preset

    preset = load_preset("bench")
    sc = scenarios.build(scenarios.ScenarioSpec(name="step"), preset.dt_s)
    runs: dict[str, Any] = {}
    with tempfile.TemporaryDirectory(prefix="hil-bench-fmu-mem-") as d:
        fmu = _export(Path(d), preset, sc, "2")
        for name, dur in (("short", short_s), ("long", long_s)):
            runs[name] = {"duration_s": dur, **run_child(
                ["sim", "--duration-s", f"{dur:g}", "--plant-fmu", str(fmu), "--out",
                 str(Path(d) / f"sim-{name}")])}
    ratio = runs["long"]["max_rss_kib"] / max(1, runs["short"]["max_rss_kib"])
    return {**runs, "ratio_long_over_short": ratio, "target_ratio": TARGET_RATIO,
            "target_met": ratio <= TARGET_RATIO}


def markdown(cost: dict[str, Any], mem: dict[str, Any] | None) -> list[str]:
    """The BENCHMARKS.md lines of :func:`tick_cost` and :func:`memory`."""
    def row(name: str, key: str) -> str:
        w, c = cost[f"{key}_wall"], cost[f"{key}_cpu"]
        return (f"| {name} | {c['mean_us']:.1f} | {c['p50_us']:.0f} / {c['p99_us']:.0f} | "
                f"{w['mean_us']:.1f} | {w['p50_us']:.0f} / {w['p99_us']:.0f} / "
                f"{w['p99_9_us']:.0f} / {w['max_us']:.0f} | {c['ticks']} |")

    met = "met" if cost["target_met"] else "**missed**"
    lo = cost["loop"]
    f, b = cost["fmu_cpu"]["mean_us"], cost["builtin_cpu"]["mean_us"]
    out = ["| plant | CPU µs mean | CPU p50 / p99 | wall µs mean | wall p50 / p99 / p99.9 / "
           "max | ticks |", "|---|---|---|---|---|---|",
           row(f"FMU (FMI {cost['fmi_version']}.0, hil fmu-export of bench)", "fmu"),
           row("built-in plant.Plant (same ticks)", "builtin"), "",
           f"FMU plant {f:.1f} µs of CPU per tick (mean) against the target of "
           f"{cost['target_us']:g} µs at {cost['rate_hz']:g} Hz: {met}; FMU / built-in: "
           f"{f / b:.2f}. The loop: {lo['ticks']} ticks, {lo['overruns']} overruns, "
           f"{lo['safe_state_entries']} safe-state entries, ended {cost['ended']}; load "
           f"average (1, 5, 15 min) start / end {cost['load_average_start_end'][0]} / "
           f"{cost['load_average_start_end'][1]} on {cost['cpu']}."]
    if mem is not None:
        s, lg = mem["short"], mem["long"]
        out += ["", "| run | max RSS | wall | exit |", "|---|---|---|---|",
                f"| hil sim --plant-fmu, {s['duration_s']:g} s | {s['max_rss_kib']} KiB | "
                f"{s['wall_s']:.1f} s | {s['exit_code']} |",
                f"| hil sim --plant-fmu, {lg['duration_s']:g} s | {lg['max_rss_kib']} KiB | "
                f"{lg['wall_s']:.1f} s | {lg['exit_code']} |", "",
                f"long / short: {mem['ratio_long_over_short']:.3f} (target <= "
                f"{mem['target_ratio']:g}: {'met' if mem['target_met'] else '**missed**'})."]
    return out


def main(argv: list[str]) -> int:
    seconds = float(argv[0]) if argv else 60.0
    mem = memory(float(argv[1]), float(argv[2])) if len(argv) >= 3 else None
    cost = tick_cost(seconds)
    print(json.dumps({"tick_cost": cost, "memory": mem}, indent=1, default=str))
    print("\n".join(markdown(cost, mem)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
