"""Realtime and lock-step runs of plant + software DSP through ``hil.run.bridge.run_loop``.

Each figure comes from the run's own summary.json ``loop`` section (the plant side's
counters and 1 µs histograms), not from anything measured here. udp_multicast runs the
DSP as a ``hil dsp`` child process, as ``hil loop --bus udp`` does.
"""

from __future__ import annotations

import dataclasses
import os
import time
from pathlib import Path
from typing import Any

from hil.bench.busload import bus_load
from hil.bench.floor import spin_floor
from hil.errors import ConfigError
from hil.loop import rt
from hil.loop.affinity import allowed_cpus, pin

TARGETS = {"overruns": 0, "jitter_p99.9_us": 100.0, "rtt_p99_us": 300.0,
           "fraction_on_time": 0.999}


def run(out_dir: Path, bus: str, rate_hz: float, duration_s: float, mode: str = "realtime",
        spin_s: float = 0.002, cpus: tuple[int, int] | None = None,
        status: Any = None, timer: Any = None) -> dict[str, Any]:
    """One ``hil loop``-equivalent run; returns its summary.

    ``status``: a :class:`hil.live.status.LiveStatus` fed from the loop's slack, as
    ``hil loop`` does on a terminal (default: none, as with ``--quiet``); ``timer`` (a
    :class:`_Timed`) times each call of its hook, snapshot included.

    ``cpus = (plant, dsp)`` pins this process for the run and the DSP process to its own
    (``hil loop --cpu P --dsp-cpu D``); the benchmark's own affinity is restored after.
    """
    from hil.config import scenarios
    from hil.config.bus_profile import load_bus_profile
    from hil.config.preset import load_preset
    from hil.run import bridge

    preset = dataclasses.replace(load_preset("bench"), rate_hz=float(rate_hz))
    scenario = scenarios.build(scenarios.ScenarioSpec(name="step", duration_s=duration_s),
                               preset.dt_s)
    profile = load_bus_profile(bus)
    hook = None
    if status is not None:
        from hil.live.status import plant_hook

        hook = plant_hook(status, scenario.duration_s, tuple(scenario.window_s))
        if timer is not None:
            hook = timer.wrap(hook)
    saved = allowed_cpus()
    if cpus is not None:
        pin(cpus[0])
    try:
        summary = bridge.run_loop(preset, scenario, profile, "smc_rbf", out_dir, mode=mode,
                                  spin_s=spin_s, status_line=hook,
                                  dsp_cpu=cpus[1] if cpus is not None else None)
    finally:
        if cpus is not None and saved:
            os.sched_setaffinity(0, saved)
    summary["cpus"] = list(cpus) if cpus is not None else None
    return summary


def pinned_pair() -> tuple[int, int] | None:
    """(plant CPU, DSP CPU) for the pinned udp runs: the last and the first allowed."""
    allowed = sorted(allowed_cpus() or ())
    return (allowed[-1], allowed[0]) if len(allowed) >= 2 else None


def loop_figures(summary: dict[str, Any], out_dir: Path) -> dict[str, Any]:
    loop = summary.get("loop") or {}
    late = loop.get("tick_late_us") or {}
    rtt = loop.get("rtt_us") or {}
    fig = {
        "bus": summary.get("bus"),
        "dsp_host": summary.get("dsp_host"),
        "rate_hz": summary.get("rate_hz"),
        "duration_s": summary.get("duration_s"),
        "ended": summary.get("ended"),
        "ticks": loop.get("ticks"),
        "overruns": loop.get("overruns"),
        "jitter_us": {k: late.get(k) for k in ("p50", "p99", "p99.9", "max")},
        "rtt_us": {k: rtt.get(k) for k in ("p50", "p99")},
        "commands_late": loop.get("commands_late"),
        "commands_missing": loop.get("commands_missing"),
        "fraction_on_time": loop.get("fraction_on_time"),
        "cpu_percent": loop.get("cpu_percent"),
        "wall_time_s": loop.get("wall_time_s"),
        "first_fault": loop.get("first_fault"),
        "cpus": summary.get("cpus"),
        "rt": loop.get("rt") or {},
        "os": loop.get("os") or {},
        "run_dir": str(out_dir),
    }
    met = {
        "overruns": fig["overruns"] == 0,
        "jitter_p99.9_us": late.get("p99.9") is not None and late["p99.9"] <= 100.0,
        "rtt_p99_us": rtt.get("p99") is not None and rtt["p99"] <= 300.0,
        "fraction_on_time": (fig["fraction_on_time"] or 0.0) >= 0.999,
    }
    fig["targets_met"] = met
    return fig


def realtime_matrix(out_root: Path, duration_s: float, rates: tuple[float, ...] = (1000, 2000),
                    buses: tuple[str, ...] = ("virtual", "udp")) -> dict[str, Any]:
    """Realtime runs for each (bus, rate), and the bus load of each from its traffic.log."""
    from hil.config.bus_profile import load_bus_profile

    runs: list[dict[str, Any]] = []
    loads: list[dict[str, Any]] = []
    pair = pinned_pair()
    cases = [(bus, None) for bus in buses]
    if pair is not None:
        # a DSP in its own process: once unpinned (the default), once on a CPU of its own
        cases += [(bus, pair) for bus in buses if load_bus_profile(bus).host_dsp == "process"]
    for bus, cpus in cases:
        for rate in rates:
            pinned = f"-cpu{cpus[0]}-dsp{cpus[1]}" if cpus else ""
            out = out_root / f"realtime-{bus}{pinned}-{rate:g}hz"
            # the machine's floor in the minute before: an empty loop on the same deadlines
            before = spin_floor(duration_s, rate)
            summary = run(out, bus, rate, duration_s, cpus=cpus)
            runs.append({**loop_figures(summary, out), "floor": before})
            if bus == buses[0] and cpus is None:
                ticks = (summary.get("loop") or {}).get("ticks") or 0
                loads.append({"run_dir": str(out), **bus_load(
                    out / "traffic.log", ticks / rate, ticks, rate)})
    return {
        "what": f"hil.run.bridge.run_loop realtime, step scenario, smc_rbf, bench preset, "
                f"{duration_s:g} s per run; figures from each run's summary.json loop section "
                "(tick-start lateness vs the absolute deadline, rtt = measurement sent -> "
                "answering command received, both on the plant side); before each run, "
                "for as long, the machine's floor (hil/bench/floor.py: the same "
                "deadlines and busy wait with nothing in the tick but 100 µs of spinning)",
        "targets": TARGETS,
        "runs": runs,
        "bus_load": loads,
    }


RT_KNOBS = {"priority": 50, "lock_memory": True}  # --rt-priority 50 --lock-memory


def rt_knobs_pair(out_root: Path, duration_s: float, rate_hz: float = 1000.0,
                  bus: str = "virtual") -> dict[str, Any]:
    """The same realtime run without, then with ``--rt-priority 50 --lock-memory``, back to
    back, each after its floor measured under the same knobs (an empty loop, as FIFO and
    locked memory would serve it). Where the knobs are refused, that run records the
    one-line refusal instead."""
    runs: list[dict[str, Any]] = []
    for knobs in ({}, RT_KNOBS):
        label = "--rt-priority 50 --lock-memory" if knobs else "none"
        try:
            applied = rt.apply(**knobs)
        except ConfigError as exc:
            runs.append({"knobs": label, "refused": str(exc)})
            continue
        out = out_root / f"realtime-{bus}-{rate_hz:g}hz-{'rt' if knobs else 'plain'}"
        try:
            before = spin_floor(duration_s, rate_hz)
            summary = run(out, bus, rate_hz, duration_s)
        finally:
            applied.restore()
        runs.append({**loop_figures(summary, out), "knobs": label, "floor": before})
    return {
        "what": f"{bus} bus, {rate_hz:g} Hz, {duration_s:g} s, unpinned: the run and its floor "
                "without the knobs, then both with --rt-priority 50 --lock-memory (SCHED_FIFO "
                "for the loop thread, mlockall); a figure, not a target: RT throttling "
                "(sched_rt_runtime_us) can stop a FIFO loop that busy-waits for up to 50 ms "
                "a second",
        "runs": runs,
    }


class _RichThread:
    """The alternative not taken, measured beside it: rich's ``Live`` in the loop's own
    process, redrawn by its auto_refresh thread 4 times a second (the hook only swaps the
    renderable); that thread needs the GIL for each frame it draws."""

    def __init__(self, screen: Any) -> None:
        from rich.console import Console
        from rich.live import Live

        self.shown = self.dropped = 0
        self.live = Live(console=Console(file=screen, force_terminal=True), auto_refresh=True,
                         refresh_per_second=4, redirect_stdout=False, redirect_stderr=False)
        self.live.start()

    def show(self, snap: dict[str, Any]) -> None:
        from hil.live.view import renderable

        self.shown += 1
        self.live.update(renderable(snap), refresh=False)

    def close(self) -> None:
        self.live.stop()


class _Timed:
    """Times each call of the status hook in the loop (snapshot and hand-over), in µs: what
    the loop spends per status, in its slack."""

    def __init__(self) -> None:
        self.us: list[float] = []

    def wrap(self, hook: Any) -> Any:
        def timed(*args: Any) -> None:
            t0 = time.perf_counter()
            hook(*args)
            self.us.append((time.perf_counter() - t0) * 1e6)

        return timed

    def figures(self) -> dict[str, Any]:
        us = sorted(self.us)
        return {"calls": len(us), "p50": us[len(us) // 2] if us else None,
                "max": us[-1] if us else None}


STATUS_WAYS = {"none": "none (--quiet)",
               "viewer": "terminal: rich in the viewer process (hil.live.view)",
               "thread": "not taken: rich Live auto_refresh thread in the loop's process"}


def status_pair(out_root: Path, duration_s: float, rate_hz: float = 1000.0,
                bus: str = "virtual", ways: tuple[str, ...] = ("none", "viewer", "thread")
                ) -> dict[str, Any]:
    """The same realtime run without the live status, with it as on a terminal, and with
    the alternative not taken (:class:`_RichThread`), each after its floor. The status is
    forced to terminal mode (``HIL_STATUS=tty``) and drawn into /dev/null: what a terminal
    does with the bytes is not the loop's cost."""
    from hil.live.status import ENV, LiveStatus

    runs: list[dict[str, Any]] = []
    for way in ways:
        out = out_root / f"realtime-{bus}-{rate_hz:g}hz-status-{way}"
        before = spin_floor(duration_s, rate_hz)
        status: Any = None
        saved = os.environ.get(ENV)
        with open(os.devnull, "w") as screen:
            try:
                os.environ[ENV] = "tty"
                if way == "viewer":
                    status = LiveStatus("tty", screen)
                elif way == "thread":
                    status = _RichThread(screen)
                timed = _Timed() if status is not None else None
                summary = run(out, bus, rate_hz, duration_s, status=status, timer=timed)
            finally:
                if status is not None:
                    status.close()
                if saved is None:
                    os.environ.pop(ENV, None)
                else:
                    os.environ[ENV] = saved
        runs.append({**loop_figures(summary, out), "floor": before, "status": STATUS_WAYS[way],
                     "snapshots": status.shown if status else 0,
                     "dropped": status.dropped if status else 0,
                     "show_us": timed.figures() if timed else None})
    return {
        "what": f"{bus} bus, {rate_hz:g} Hz, {duration_s:g} s each, unpinned, back to back: "
                "the run and its floor without the live status (as --quiet), with it as on a "
                "terminal (HIL_STATUS=tty: snapshots in the loop's slack every 250 ms and at "
                "each tenth, drawn by the viewer process into /dev/null), and with the "
                "alternative not taken (rich's Live auto_refresh thread in the loop's own "
                "process, 4 frames a second)",
        "runs": runs,
    }


def lockstep(out_root: Path, duration_s: float,
             buses: tuple[str, ...] = ("virtual", "udp")) -> dict[str, Any]:
    runs = []
    for bus in buses:
        out = out_root / f"lockstep-{bus}"
        summary = run(out, bus, 1000.0, duration_s, mode="lockstep")
        loop = summary.get("loop") or {}
        wall = loop.get("loop_time_s") or loop.get("wall_time_s") or 0.0
        ticks = loop.get("ticks") or 0
        runs.append({"bus": summary.get("bus"), "ticks": ticks, "wall_time_s": wall,
                     "ticks_per_s": ticks / wall if wall else None, "ended": summary.get("ended"),
                     "target_wall_s_per_10000_ticks": 3.0,
                     "target_met": bool(wall) and wall * 10000 / max(ticks, 1) <= 3.0,
                     "run_dir": str(out)})
    return {
        "what": f"hil.run.bridge.run_loop lockstep, step scenario, smc_rbf, 1 kHz plant time, "
                f"{duration_s:g} s of plant time; wall time from tick 0 to the last tick "
                "(summary.json loop_time_s: the DSP's start-up excluded); target: 10 s of "
                "1 kHz in <= 3 s",
        "runs": runs,
    }
