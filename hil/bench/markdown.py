"""bench.json -> the markdown report (runs/bench-*/bench.md and BENCHMARKS.md)."""

from __future__ import annotations

from typing import Any


def _f(v: Any, fmt: str = ".3g", unit: str = "") -> str:
    if v is None:
        return "n/a"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, (int, float)):
        return f"{v:{fmt}}{unit}"
    return str(v)


def _met(ok: Any) -> str:
    return "met" if ok else "**missed**"


def _table(header: list[str], rows: list[list[Any]]) -> list[str]:
    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    out += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return out + [""]


def render(r: dict[str, Any], quick: bool = False) -> str:
    m = r.get("machine", {})
    la0, la1 = m.get("load_average_at_start"), m.get("load_average_at_end")
    cores = m.get("cores") or 1
    # the load before the run is other processes; at the end it includes this run's own
    # busy-waiting loop (one core), so only the start says whether the machine was shared
    busy = bool(la0 and la0[0] > 0.5 * cores)
    lines = ["# Benchmarks", ""]
    lines.append("Produced by `hil bench" + (" --quick" if quick else "")
                 + " --write-benchmarks-md` (hil/bench/suite.py, hil/bench/); raw figures in "
                 "the run's bench.json. Timings are medians over repeats; comparisons are "
                 "ratios measured in the same run. The full run, one command: "
                 "`hil bench --write-benchmarks-md` (~25 min, best on a quiet machine).")
    lines.append("")
    if quick or busy:
        lines += [f"**Provisional**: {'a --quick smoke run; ' if quick else ''}"
                  f"load average {la0} at start, {la1} at end on {cores} cores "
                  "(other processes were using the machine). Realtime figures in particular "
                  "depend on it.", ""]
    lines += _table(["", ""], [
        ["date", m.get("date")], ["machine", m.get("uname")], ["CPU", m.get("cpu_model")],
        ["cores", cores], ["python", m.get("python")], ["numpy", m.get("numpy")],
        ["scipy", m.get("scipy")], ["python-can", m.get("python-can")],
        ["cantools", m.get("cantools")], ["git commit", m.get("git_commit")],
        ["load average (1, 5, 15 min) start / end", f"{la0} / {la1}"],
        ["total wall time", _f(r.get("total_wall_s"), ".0f", " s")]])
    for name, fn in (("offline", _offline), ("batch", _batch), ("codec", _codec),
                     ("dspkit", _dspkit), ("realtime", _realtime), ("lockstep", _lockstep),
                     ("reliability", _reliability), ("memory", _memory)):
        sec = r.get(name)
        if sec is None:
            continue
        if "error" in sec:
            lines += [f"## {name}", "", f"**failed**: {sec['error']}", ""]
            continue
        lines += fn(sec)
    return "\n".join(lines) + "\n"


def _offline(s: dict[str, Any]) -> list[str]:
    c, v = s["closed_loop"], s["vs_scipy"]
    out = ["## 1. Offline closed loop", "", c["what"] + ".", ""]
    out += _table(["figure", "value", "target", ""], [
        ["ticks/s", _f(c["ticks_per_s"], ".0f"), "", ""],
        ["µs per tick", _f(c["us_per_tick"], ".1f"), "", ""],
        ["real-time factor", _f(c["realtime_factor"], ".1f", "x"), ">= 20x",
         _met(c["target_met"])]])
    out += [v["what"] + ".", ""]
    rows = [["our RK4 (plant.Plant)", _f(v["rk4_max_angle_error_rad"], ".2e"), "fixed 1 ms",
             _f(v["ours_us_per_tick"], ".1f"), "1"]]
    for name, sv in v["scipy"].items():
        rows.append([f"solve_ivp RK45, {name.replace('_', ' ')}",
                     _f(sv["max_angle_error_rad"], ".2e"),
                     f"rtol {sv['rtol']:g}" + ("" if sv["accuracy_matched"] else
                                               " (ladder end: not matched)"),
                     _f(sv["us_per_tick"], ".1f"),
                     _f(sv["speed_ratio_ours_over_scipy"], ".1f", "x slower")])
    out += _table(["integrator", "max angle error vs DOP853 1e-12 (rad)", "setting",
                   "µs per tick", "time ratio vs ours"], rows)
    out += ["Matched: the ODE, the ZOH torque sequence of the recorded run and the exactly "
            "solved current-loop lag; scipy's rtol is the loosest whose error is <= RK4's. "
            "Restarted at each tick scipy cannot take fewer than one step per tick, so its "
            "error there is below RK4's even at rtol 1e-3. The controller is not part of this "
            "comparison.", ""]
    if not c["target_met"]:
        out += ["Missed: the 20x target is for the whole closed loop in pure Python; the "
                "SMC-RBF controller's update and the per-tick signals row cost most of each "
                f"tick ({c['us_per_tick']:.0f} µs per tick against "
                f"{v['ours_us_per_tick']:.0f} µs for the plant alone).", ""]
    if "compiled" in s:
        out += _compiled(s["compiled"])
    return out


def _compiled(c: dict[str, Any]) -> list[str]:
    if "skipped" in c:
        return ["### Compiled path (hil sim --dsp-impl c)", "", f"Not measured: {c['skipped']}",
                ""]
    out = ["### Compiled path (hil sim --dsp-impl c)", "", c["what"] + ".", ""]
    out += _table(["figure", "value", "target", ""], [
        ["ticks/s", _f(c["ticks_per_s"], ".0f"), "", ""],
        ["real-time factor", _f(c["realtime_factor"], ".1f", "x"),
         f">= {c['target_realtime_factor']:g}x", _met(c["target_met"])]])
    if not c["target_met"]:
        out += ["Missed: the law, the plant and the signals rows run in C a block of ticks "
                "at a time; what is left per tick is Python's: formatting the CSV row, the "
                "streaming metrics (hil.record.metrics) and the plant's gyro-noise draws "
                "(cProfile of a 10 s run).", ""]
    return out


def _batch(s: dict[str, Any]) -> list[str]:
    b = s["road_runs"]
    out = ["## 2. Batch (BatchPlant)", "", b["what"] + ".", ""]
    out += _table(["figure", "value", "target", ""], [
        ["batch plant-steps/s", _f(b["batch_plant_steps_per_s"], ".3g"), ">= 1e6",
         _met(b["target_met"])],
        ["one-by-one plant-steps/s", _f(b["one_by_one_plant_steps_per_s"], ".3g"), "", ""],
        ["ratio batch / one by one", _f(b["speed_ratio_batch_over_one_by_one"], ".1f", "x"),
         "", ""],
        [f"one by one, all {b['runs']} runs (scaled from {b['one_by_one_subset']})",
         _f(b["one_by_one_wall_s_scaled"], ".1f", " s"), "", ""],
        ["batch wall time", _f(b["batch_wall_s"], ".2f", " s"), "", ""]])
    sc = s.get("bare_step_scaling", {})
    out += [sc.get("what", "") + ":", ""]
    out += _table(["runs", "kernel", "plant-steps/s"], [
        [x["runs"], x.get("kernel", "numpy"), _f(x["plant_steps_per_s"], ".3g")]
        for x in sc.get("sizes", [])])
    out += [f"Each run drives on its own road (per-plant excitation); generating the "
            f"{b['runs']} roads took {_f(b.get('batch_roads_s'), '.2f', ' s')} batched (not "
            "in plant-steps/s). The campaign engine's executors (hil.engine."
            "executors: local pool, Dask) are measured below.", ""]
    if not b["target_met"]:
        out += ["Missed at this batch size: numpy's per-call overhead (~60 array operations "
                "per RK4 stage on 1000-element arrays) dominates; the bare step is faster at "
                "larger N (table above).", ""]
    return out + _sweep(s)


def _sweep(s: dict[str, Any]) -> list[str]:
    """The campaign engine (hil sweep): batched closed loop, executors, a campaign at scale."""
    out: list[str] = []
    cl = s.get("closed_loop")
    if cl:
        out += ["### Batched closed loop with the real controllers (hil sweep's engine)", "",
                f"{cl['runs']} runs per controller, each on its own ISO 8608 road E at 30 km/h "
                f"with its own gyro-noise stream (plant.Plant's), plant inertia and friction "
                f"each x U[0.7, 1.3], {cl['duration_s']:g} s at 1 kHz: the controllers' C "
                "ports (the DSP kit's laws, N contexts per call) on BatchPlant, in one "
                "process (the loop alone; roads and set-up "
                f"apart; median of {cl['repeats']}), vs the scalar path (hil sim's loop, "
                f"plant.Plant + the scalar controller) on the first {cl['subset']} cases; then "
                f"the same runs in {cl['workers']} chunks on the local executor (all cores).",
                ""]
        kernels = {c.get("kernel", "numpy") for c in cl["controllers"].values()}
        out += [f"Kernel: {', '.join(sorted(kernels))} (the plant's tick, plant/batch/c; the "
                "laws are the kit's C with every kernel); the numpy column is the same loop "
                "with kernel numpy.", ""]
        rows = []
        for name, c in cl["controllers"].items():
            rows.append([name, _f(c["batch_plant_steps_per_s"], ".3g"),
                         _f(c.get("numpy_kernel_plant_steps_per_s"), ".3g"),
                         _f(c["scalar_plant_steps_per_s"], ".3g"),
                         _f(c["ratio_batch_over_scalar"], ".1f", "x"),
                         _f(c["all_cores_loop_plant_steps_per_s"], ".3g"),
                         _f(c["all_cores_end_to_end_plant_steps_per_s"], ".3g"),
                         _f(c["max_rel_mu_difference_vs_scalar"], ".1e")])
        out += _table(["controller", "batched, 1 process", "numpy kernel", "scalar", "ratio",
                       f"batched, {cl['workers']} processes (loops)",
                       "end to end (roads, pool)", "μθ vs scalar (rel.)"], rows)
        for name, met in cl.get("targets_met", {}).items():
            c = cl["controllers"][name]
            best = max(c["batch_plant_steps_per_s"], c["all_cores_loop_plant_steps_per_s"])
            out += [f"Target (issue 12): SMC-RBF ({name}) >= 3e6 plant-steps/s at "
                    f"{cl['runs']} runs: {_met(met)} ({best:.3g})."]
        out.append("")
    ex = s.get("executors")
    if ex:
        out += ["### Executors", "",
                f"One campaign of {ex['cases']} road cases ({ex['duration_s']:g} s each, chunks "
                f"of {ex['chunk_size']}) through hil.campaign.sweep.run_sweep on 1 and 2 "
                "workers (the pool's or cluster's start and each worker's warm-up, imports "
                "and the C kernels loaded, excluded: the steady state); per-chunk overhead = "
                "(wall x workers - the chunks' own compute) / chunks.", ""]
        out += _table(["executor", "chunks", "wall", "overhead per chunk"], [
            [r["executor"], r["chunks"], _f(r["wall_s"], ".2f", " s"),
             _f(r["overhead_per_chunk_s"], ".3f", " s")] for r in ex["runs"].values()])
        for kind in ("local", "dask"):
            if f"{kind}_speedup_2_over_1" in ex:
                out.append(f"- {kind}: 2 workers / 1 worker = "
                           f"{_f(ex[f'{kind}_speedup_2_over_1'], '.2f', 'x')}"
                           + (f" (target >= 1.7x: {_met(ex['target_met'])})"
                              if kind == "dask" else ""))
        if ex.get("dask_skipped"):
            out.append(f"- dask: skipped, {ex['dask_skipped']}")
        if "machine_parallel_capacity" in ex:
            cap = " / ".join(_f(c, ".2f", "x") for c in ex["machine_parallel_capacity"])
            out.append(f"- what the machine gave, before / after: 2 processes of pure Python "
                       f"ran {cap} as fast as 1 (2x on two free cores)")
        out.append("")
    sc = s.get("scale")
    if sc and "campaigns" in sc:
        out += ["### A campaign at scale", "",
                f"`hil sweep` as a child process, local executor ({sc['workers']} workers), "
                f"{sc['duration_s']:g} s runs: the four controllers on roads D/E at 20/30 km/h, "
                f"random plants and seeds, chunks of {sc.get('chunk_size')} cases in both; "
                "peak RSS of the largest process (wait4) and of the whole process tree "
                "(sampled every 0.25 s).", ""]
        out += _table(["cases", "plant-steps", "wall", "plant-steps/s", "largest process RSS",
                       "process tree peak RSS", "exit"], [
            [c["cases"], _f(c["plant_steps"], ".3g"), _f(c["wall_s"], ".1f", " s"),
             _f(c["plant_steps_per_s"], ".3g"), f"{c['max_process_rss_kib'] // 1024} MiB",
             f"{c['peak_tree_rss_kib'] // 1024} MiB", c["exit_code"]]
            for c in sc["campaigns"]])
        out += [f"Memory, large over small campaign: "
                f"{_f(sc.get('rss_ratio_big_over_small'), '.2f', 'x')} (results stream to "
                "disk; no signals are kept).", ""]
    return out


def _codec(s: dict[str, Any]) -> list[str]:
    out = ["## 3. Codec", "", s["what"] + ".", ""]
    rows = [[name, _f(v["ours_encode_us"], ".2f"), _f(v["cantools_encode_us"], ".2f"),
             _f(v["ours_decode_us"], ".2f"), _f(v["cantools_decode_us"], ".2f")]
            for name, v in s["per_message_us"].items()]
    out += _table(["message", "ours encode µs", "cantools encode µs", "ours decode µs",
                   "cantools decode µs"], rows)
    out += [f"Worst message: cantools / ours = {s['encode_ratio_cantools_over_ours']:.1f}x "
            f"(encode), {s['decode_ratio_cantools_over_ours']:.1f}x (decode).", ""]
    return out


def _dspkit(s: dict[str, Any]) -> list[str]:
    out = ["## 3b. DSP kit (C) per tick", "", s["what"], ""]
    rows = [[name, _f(v["wire_and_controller_us"], ".2f"), _f(v["controller_us"], ".2f"),
             _f(v["python_controller_update_us"], ".1f")]
            for name, v in s["per_controller"].items()]
    out += _table(["controller", "C wire + controller µs/tick", "C controller_step µs",
                   "Python update µs"], rows)
    out += [f"Target <= {s['target_smc_rbf_us']:g} µs per tick for SMC-RBF: "
            f"{_met(s['target_met'])} ({s['ticks']} ticks, best of {s['repeats']}).", ""]
    return out


def _bus_label(x: dict[str, Any]) -> str:
    cpus = x.get("cpus")
    return x["bus"] + (f", plant CPU {cpus[0]}, DSP CPU {cpus[1]}" if cpus else "")


def _realtime(s: dict[str, Any]) -> list[str]:
    out = ["## 4. Realtime loop", "", s["what"] + ".", "",
           "Targets (issue 4): 0 overruns, jitter p99.9 <= 100 µs, rtt p99 <= 300 µs, "
           ">= 99.9 % of commands on time.", ""]
    rows = []
    for x in s["runs"]:
        j, t, met = x["jitter_us"], x["rtt_us"], x["targets_met"]
        rows.append([_bus_label(x), _f(x["rate_hz"], "g", " Hz"), _f(x["duration_s"], "g", " s"),
                     f"{x['overruns']} ({_met(met['overruns'])})",
                     f"{_f(j['p50'], '.0f')} / {_f(j['p99'], '.0f')} / "
                     f"{_f(j['p99.9'], '.0f')} ({_met(met['jitter_p99.9_us'])}) / "
                     f"{_f(j['max'], '.0f')}",
                     f"{_f(t['p50'], '.0f')} / {_f(t['p99'], '.0f')} ({_met(met['rtt_p99_us'])})",
                     f"{x['commands_late']} late, {x['commands_missing']} missing; "
                     f"{_f(100 * (x['fraction_on_time'] or 0), '.2f')} % on time "
                     f"({_met(met['fraction_on_time'])})",
                     _f(x["cpu_percent"], ".0f", " %"), x["ended"]])
    out += _table(["bus", "rate", "length", "overruns", "jitter µs p50 / p99 / p99.9 / max",
                   "rtt µs p50 / p99", "commands", "CPU", "ended"], rows)
    out += ["What the machine took, per run: the empty loop's figures in the minute before "
            "(the floor), and during the run the loop thread's run delay (runnable, not "
            "running), its involuntary switches and the hypervisor's steal time (all CPUs, "
            "10 ms resolution) from summary.json `loop.os`.", ""]
    frows = []
    for x in s["runs"]:
        fl, os_ = x.get("floor") or {}, x.get("os") or {}
        fj = fl.get("tick_late_us") or {}
        frows.append([_bus_label(x), _f(x["rate_hz"], "g", " Hz"),
                      f"{fl.get('overruns')} / {_f(fj.get('p99.9'), '.0f')} / "
                      f"{_f(fj.get('max'), '.0f')}",
                      f"{x['overruns']} / {_f(x['jitter_us']['p99.9'], '.0f')} / "
                      f"{_f(x['jitter_us']['max'], '.0f')}",
                      _f(os_.get("run_delay_ms"), ".1f", " ms"),
                      os_.get("involuntary_switches"),
                      _f(os_.get("steal_ms_all_cpus"), ".0f", " ms")])
    out += _table(["bus", "rate", "floor: overruns / p99.9 / max µs",
                   "loop: overruns / p99.9 / max µs", "run delay", "involuntary switches",
                   "steal"], frows)
    out += ["Reading it: where the floor misses too, no Python loop could have met the "
            "target in that minute on this machine; a stall of the whole virtual CPU "
            "(steal) makes every tick after it late until the loop has caught up (counted "
            "as overruns, never skipped). On udp_multicast the DSP is a second process "
            "that blocks in its receive and has to be woken for every round trip.", ""]
    out += _rt_knobs(s.get("rt_knobs"))
    out += _status_pair(s.get("status"))
    out += _scope_pair(s.get("scope"))
    out += ["## 5. CAN bus load at 1 Mbit/s", "",
            "From the frames in each virtual-bus run's traffic.log; worst-case stuffed frame "
            "length incl. interframe space 47 + 8·DLC + floor((34 + 8·DLC − 1)/4) bits "
            "(Davis, Burns, Bril, Lukkien 2007, Eq. 4; 135 bits for DLC 8). Highest loop "
            "rate = (bitrate − periodic status bits/s) / bits per tick.", ""]
    out += _table(["loop rate", "frames by ID", "bits per tick", "load", "highest rate the bus "
                   "allows"], [[_f(x["rate_hz"], "g", " Hz"),
                                ", ".join(f"{k}: {n}"
                                          for k, n in sorted(x["frames_by_id"].items())),
                                _f(x["bits_per_tick"], ".1f"), _f(x["load_percent"], ".1f", " %"),
                                _f(x["max_loop_rate_hz"], ".0f", " Hz")]
                               for x in s["bus_load"]])
    return out


def _rt_knobs(s: dict[str, Any] | None) -> list[str]:
    """The realtime run without and with --rt-priority 50 --lock-memory, floor beside each."""
    if not s:
        return []
    out = ["### Real-time knobs", "", s["what"] + ".", ""]
    rows = []
    for x in s["runs"]:
        if "refused" in x:
            rows.append([x["knobs"], f"refused: {x['refused']}", "", "", "", "", ""])
            continue
        fl, os_, knobs = x.get("floor") or {}, x.get("os") or {}, x.get("rt") or {}
        fj, j = fl.get("tick_late_us") or {}, x["jitter_us"]
        rows.append([x["knobs"],
                     f"{knobs.get('policy')} {knobs.get('priority')}, memory "
                     f"{'locked' if knobs.get('memory_locked') else 'not locked'}",
                     f"{fl.get('overruns')} / {_f(fj.get('p99.9'), '.0f')} / "
                     f"{_f(fj.get('max'), '.0f')}",
                     f"{x['overruns']} / {_f(j['p99.9'], '.0f')} / {_f(j['max'], '.0f')}",
                     f"{_f(x['rtt_us']['p50'], '.0f')} / {_f(x['rtt_us']['p99'], '.0f')}",
                     _f(os_.get("run_delay_ms"), ".1f", " ms"),
                     os_.get("involuntary_switches")])
    out += _table(["knobs", "in force (summary.json loop.rt)", "floor: overruns / p99.9 / max µs",
                   "loop: overruns / p99.9 / max µs", "rtt µs p50 / p99", "run delay",
                   "involuntary switches"], rows)
    return out


def _paired_run_cells(x: dict[str, Any]) -> list[str]:
    """One run of a with/without pair: its floor, lateness, round trip, commands, run delay."""
    fl, os_ = x.get("floor") or {}, x.get("os") or {}
    fj, j = fl.get("tick_late_us") or {}, x["jitter_us"]
    return [f"{fl.get('overruns')} / {_f(fj.get('p99.9'), '.0f')} / {_f(fj.get('max'), '.0f')}",
            f"{x['overruns']} / {_f(j['p50'], '.0f')} / {_f(j['p99'], '.0f')} / "
            f"{_f(j['p99.9'], '.0f')} / {_f(j['max'], '.0f')}",
            f"{_f(x['rtt_us']['p50'], '.0f')} / {_f(x['rtt_us']['p99'], '.0f')}",
            f"{x['commands_late']} late, {x['commands_missing']} missing",
            _f(os_.get("run_delay_ms"), ".1f", " ms")]


def _status_pair(s: dict[str, Any] | None) -> list[str]:
    """The realtime run without and with the live status, floor beside each."""
    if not s:
        return []
    out = ["### Live status", "", s["what"] + ".", ""]
    rows = []
    for x in s["runs"]:
        show = x.get("show_us") or {}
        rows.append([x["status"], f"{x['snapshots']} ({x['dropped']} dropped)",
                     f"{_f(show.get('p50'), '.0f')} / {_f(show.get('max'), '.0f')}",
                     *_paired_run_cells(x)])
    out += _table(["status", "snapshots", "loop's time per status µs p50 / max",
                   "floor: overruns / p99.9 / max µs",
                   "loop: overruns / lateness µs p50 / p99 / p99.9 / max", "rtt µs p50 / p99",
                   "commands", "run delay"], rows)
    return out


def _scope_pair(s: dict[str, Any] | None) -> list[str]:
    """The realtime run without and with the scope attached, floor beside each."""
    if not s:
        return []
    out = ["### Scope attached", "", s["what"] + ".", ""]
    if "skipped" in s:
        return out + [f"Not measured: {s['skipped']}.", ""]
    rows = []
    for x in s["runs"]:
        if "skipped" in x:
            rows.append([x["scope"], f"not measured: {x['skipped']}", "", "", "", "", ""])
            continue
        rows.append([x["scope"], *_paired_run_cells(x),
                     " / ".join(_f(x.get(k), ".2f", " s") for k in ("scope_cpu_s",
                                                                     "browser_cpu_s"))])
    out += _table(["scope", "floor: overruns / p99.9 / max µs",
                   "loop: overruns / lateness µs p50 / p99 / p99.9 / max", "rtt µs p50 / p99",
                   "commands", "run delay", "CPU in the run: scope / browser"], rows)
    return out


def _lockstep(s: dict[str, Any]) -> list[str]:
    out = ["## 6. Lock-step throughput", "", s["what"] + ".", ""]
    out += _table(["bus", "ticks", "wall", "ticks/s", "10 s at 1 kHz in <= 3 s", "ended"],
                  [[x["bus"], x["ticks"], _f(x["wall_time_s"], ".2f", " s"),
                    _f(x["ticks_per_s"], ".0f"), _met(x["target_met"]), x["ended"]]
                   for x in s["runs"]])
    return out


def _reliability(s: dict[str, Any]) -> list[str]:
    fm, fz, so, bc = s["fault_matrix"], s["fuzz"], s["soak"], s["bad_config"]
    out = ["## 7. Reliability", "", "### Fault matrix", "", fm["what"] + ".", ""]
    rows = []
    for c in fm["cases"]:
        w, rec = c["watchdog"], c["recording"]
        inj = ", ".join(f"{k} {v}" for k, v in c["injected"].items() if v) or "-"
        rows.append([c["case"], inj, _f(c["within_limits"]),
                     f"{'tripped' if w['tripped'] else 'no trip'}"
                     f"{' (' + str(w['first_fault']) + ')' if w['tripped'] else ''}: "
                     f"{'ok' if w['verdict_ok'] else '**wrong**'}",
                     _f(w["ms_from_fault_to_safe"], ".1f", " ms"),
                     _f(w["ms_from_last_valid_command_to_safe"], ".1f", " ms"),
                     f"{rec['rows_lost']} rows, {rec['frames_lost']} frames", c["ended"]])
    out += _table(["fault", "injected", "within limits", "watchdog", "fault -> safe",
                   "last valid cmd -> safe", "lost from recording", "ended"], rows)
    out += ["Watchdog verdict from signals.csv's cmd_age_ticks: no trip is right when no "
            "command gap exceeded watchdog + 1 tick; a trip is right at a gap of >= watchdog "
            "- 1 tick; stall and death must trip. Limits: commands within the wire's range, "
            "applied torques within the actuators' joint-side limits, elevation in "
            "−9…+20°.", ""]
    rec = fz["recording"]
    out += ["### Bad input (fuzz)", "", fz["what"] + ".", ""]
    out += _table(["frames injected", "crashes", "plant rejections by reason",
                   "safe-state entries", "lost from recording"],
                  [[fz["frames_injected"], f"{fz['crashes']} ({_met(fz['crashes'] == 0)})",
                    ", ".join(f"{k} {v}"
                              for k, v in sorted(fz["plant_rejected_by_reason"].items())),
                    f"{fz['safe_state_entries']} ({fz['first_fault'] or '-'})",
                    f"{rec['rows_lost']} rows, {rec['frames_lost']} frames"]])
    out += ["A safe-state entry here is the bad-frame trip doing its job (10 rejected frames "
            "in a row, e.g. when a fuzzed frame with a valid CRC broke the DSP's counter "
            "sequence and it skipped an answer).", ""]
    rec = so["recording"]
    out += ["### Soak", "", so["what"] + ".", ""]
    out += _table(["ticks", "overruns", "jitter p99.9 / max µs", "max RSS", "recording",
                   "ended"],
                  [[so["ticks"], so["overruns"],
                    f"{_f((so['jitter_us'] or {}).get('p99.9'), '.0f')} / "
                    f"{_f((so['jitter_us'] or {}).get('max'), '.0f')}",
                    f"{so['max_rss_kib']} KiB",
                    f"{rec['rows_lost']} rows, {rec['frames_lost']} frames lost", so["ended"]]])
    out += ["### Bad configuration", "", bc["what"] + ".", ""]
    out += _table(["case", "exit", "lines", "ok", "message"],
                  [[c["case"], c["exit_code"], c["stderr_lines"], _met(c["ok"]),
                    "`" + c["message"].replace("|", "\\|")[:160] + "`"] for c in bc["cases"]])
    return out


def _memory(s: dict[str, Any]) -> list[str]:
    sim, loop = s["sim"], s["loop"]
    out = ["## 8. Memory and recording size", "", s["what"] + ".", ""]
    rows = [[f"hil sim, {sim[k]['duration_s']:g} s", f"{sim[k]['max_rss_kib']} KiB",
             _f(sim[k]["wall_s"], ".1f", " s"), sim[k]["exit_code"]] for k in ("short", "long")]
    rows.append([f"hil loop realtime, {loop['duration_s']:g} s", f"{loop['max_rss_kib']} KiB",
                 _f(loop["wall_s"], ".1f", " s"), loop["exit_code"]])
    out += _table(["run", "max RSS", "wall", "exit"], rows)
    out += [f"hil sim long / short: {sim['ratio_long_over_short']:.3f} (target <= "
            f"{sim['target_ratio']:g}: {_met(sim['target_met'])}).", ""]
    fmt_rows = [[x["signals"], x.get("skipped") or _f(x.get("bytes_per_s"), ".3g", " B/s")]
                for x in s["formats"]]
    fmt_rows.append(["traffic.log (hil loop)", _f(loop.get("traffic_bytes_per_s"), ".3g",
                                                  " B/s")])
    out += _table(["file", "bytes per second of run at 1 kHz"], fmt_rows)
    if s.get("replay"):
        from hil.bench import replay_memory

        out += replay_memory.render(s["replay"])
    return out
