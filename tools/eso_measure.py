"""Measure controllers with and without the disturbance observer (docs/disturbance.md).

Every run is ``hil sim``'s scalar loop (hil.run.sim.run_offline, the bench preset, the
Python laws): the ``+eso`` rows have no batched twin, so the whole table uses the one path.
Per case it reports μθ (Eq. 17, 6-10 s, as summary.json) per axis, and the commanded
torque's total variation over the same window, Σ|τ_k − τ_{k−1}| / window (N·m/s); for the
step, overshoot and settling time (summary.json's).

    python tools/eso_measure.py table --seeds 0,1,2,3,4 --workers 2 > table.md
    python tools/eso_measure.py tune --workers 2        # ω_o on the training seeds only

Training roads and seeds are docs/tuning.md's (D20 seed 100, E30 seed 101); the held-out
table uses seeds 0-4 (tests/hil/test_tuning.py keeps the two sets disjoint).
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import sys
from concurrent.futures import ProcessPoolExecutor
from typing import Any

import numpy as np

MISMATCH = "inertia=1.3,friction=2,unbalance=3"
DEFAULT_CONTROLLERS = ("pid", "pid+eso", "pid+level", "pid+level+eso", "smc", "smc+eso",
                       "smc+level", "smc+level+eso", "smc_rbf", "smc_rbf+eso",
                       "smc_rbf_paper", "smc_rbf_paper+eso", "adrc")
TRAINING = (("D", 20.0, 100), ("E", 30.0, 101))
#: the issue's held-out cases: (label, road class, speed, mismatch)
CASES = (("E30 mism", "E", 30.0, MISMATCH), ("F20 mism", "F", 20.0, MISMATCH),
         ("E30 nom", "E", 30.0, None))


def run_case(controller: str, scenario: str, road: str | None, speed: float | None,
             mismatch: str | None, seed: int, gains: dict[str, Any] | None = None
             ) -> dict[str, Any]:
    """One ``hil sim`` run in-process; ``gains`` override the preset's for ``controller``."""
    from hil.api.options import namespace, preset_from_args, scenario_spec
    from hil.config import scenarios
    from hil.controllers import variants
    from hil.run.sim import run_offline

    opts: dict[str, Any] = {"controller": controller, "scenario": scenario, "seed": seed,
                            "mismatch": mismatch}
    if scenario == "road":
        opts.update(road_class=road, speed_kmh=speed)
    args = namespace(**opts)
    preset = preset_from_args(args)
    if controller.startswith("smc+level") and not gains:
        # the bias node's T_a: smc_rbf's tuned adapt_time_s (smc is not tuned on its own)
        gains = {"integral_time_s": preset.controllers["smc_rbf"]["adapt_time_s"]}
    if gains:
        ctl = dict(preset.controllers)
        ctl[controller] = {**variants.preset_gains(preset.controllers, controller), **gains}
        preset = dataclasses.replace(preset, controllers=ctl)
    sc = scenarios.build(scenario_spec(args), preset.dt_s)
    res = run_offline(preset, sc, controller, None, seed=seed, keep_signals=True)
    sig = res.signals
    assert sig is not None
    t = np.asarray(sig["t_s"])
    lo, hi = sc.window_s
    w = (t >= lo) & (t <= hi)
    out: dict[str, Any] = {"controller": controller, "seed": seed}
    for ax in ("az", "el"):
        m = res.summary["metrics"][ax]
        tau = np.asarray(sig[f"tau_cmd_{ax}_nm"])[w]
        out[f"mu_{ax}_mrad"] = 1e3 * m["mean_abs_error_rad"]
        out[f"tv_{ax}_knm_s"] = float(np.sum(np.abs(np.diff(tau)))) / (hi - lo) / 1e3
        out[f"os_{ax}"] = m["overshoot"]
        out[f"ts_{ax}_s"] = m["settling_time_s"]
    out["clipped"] = res.summary.get("commands_clipped_by_controller")
    return out


def _star(a: tuple[Any, ...]) -> dict[str, Any]:
    return run_case(*a)


def stats(vals: list[float], digits: int = 3) -> str:
    """mean ± sd (worst, the largest) of one column over the seeds."""
    mean = statistics.fmean(vals)
    sd = statistics.stdev(vals) if len(vals) > 1 else 0.0
    return f"{mean:.{digits}f} ± {sd:.{digits}f} ({max(vals):.{digits}f})"


def table(controllers: list[str], seeds: list[int], workers: int) -> None:
    jobs = [(c, "road", r, v, mm, s) for (_, r, v, mm) in CASES for c in controllers
            for s in seeds]
    jobs += [(c, "step", None, None, None, 0) for c in controllers]
    with ProcessPoolExecutor(workers) as ex:
        res = list(ex.map(_star, jobs))
    k = 0
    for label, _, _, _ in CASES:
        print(f"\n### {label} (seeds {','.join(map(str, seeds))}): mean ± sd (worst seed)\n")
        print("| controller | μθ az mrad | μθ el mrad | TV az kN·m/s | TV el kN·m/s |")
        print("|---|---|---|---|---|")
        for c in controllers:
            rs = res[k:k + len(seeds)]
            k += len(seeds)
            print(f"| {c} | {stats([r['mu_az_mrad'] for r in rs])} | "
                  f"{stats([r['mu_el_mrad'] for r in rs])} | "
                  f"{stats([r['tv_az_knm_s'] for r in rs], 0)} | "
                  f"{stats([r['tv_el_knm_s'] for r in rs], 0)} |")
    print("\n### nominal step (Eq. 16)\n")
    print("| controller | overshoot az | overshoot el | settling az s | settling el s |")
    print("|---|---|---|---|---|")

    def f(v: Any, pct: bool = False) -> str:
        return "n/a" if v is None else (f"{100 * v:.1f} %" if pct else f"{v:.2f}")

    for c in controllers:
        r = res[k]
        k += 1
        print(f"| {c} | {f(r['os_az'], True)} | {f(r['os_el'], True)} | {f(r['ts_az_s'])} | "
              f"{f(r['ts_el_s'])} |")


def tune(controllers: list[str], omegas: list[float], workers: int) -> None:
    """μθ and TV on the training roads/seeds (nominal and under the mismatch) per ω_o."""
    jobs = []
    for c in controllers:
        for w in omegas:
            g = {"eso_omega_o_rad_s": [w, w]}
            for r, v, s in TRAINING:
                for mm in (None, MISMATCH):
                    jobs.append((c, "road", r, v, mm, s, g))
            jobs.append((c, "step", None, None, None, 100, g))
    with ProcessPoolExecutor(workers) as ex:
        res = list(ex.map(_star, jobs))
    print("| controller | ω_o | mean μθ az | mean μθ el | mean TV az | mean TV el | step os el |")
    print("|---|---|---|---|---|---|---|")
    n = len(TRAINING) * 2 + 1
    for i in range(0, len(res), n):
        rs, st = res[i:i + n - 1], res[i + n - 1]
        c, w = jobs[i][0], jobs[i][6]["eso_omega_o_rad_s"][0]
        print(f"| {c} | {w:g} | {statistics.fmean(r['mu_az_mrad'] for r in rs):.4f} | "
              f"{statistics.fmean(r['mu_el_mrad'] for r in rs):.4f} | "
              f"{statistics.fmean(r['tv_az_knm_s'] for r in rs):.0f} | "
              f"{statistics.fmean(r['tv_el_knm_s'] for r in rs):.0f} | "
              f"{st['os_el']} |")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("what", choices=("table", "tune"))
    p.add_argument("--controllers", default=",".join(DEFAULT_CONTROLLERS))
    p.add_argument("--seeds", default="0,1,2,3,4")
    p.add_argument("--omegas", default="50,100,200,400")
    p.add_argument("--workers", type=int, default=1)
    a = p.parse_args(argv)
    cs = [c for c in a.controllers.split(",") if c]
    if a.what == "table":
        table(cs, [int(s) for s in a.seeds.split(",")], a.workers)
    else:
        tune(cs, [float(w) for w in a.omegas.split(",")], a.workers)
    return 0


if __name__ == "__main__":
    sys.exit(main())
