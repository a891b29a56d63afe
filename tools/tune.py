"""Tune SMC-RBF, SMC and PID for the bench preset with one procedure and the same effort.

Every controller gets the same cost (:func:`cost_from_runs`), the same torque limits (the
actuators' joint limits, :func:`joint_limits_nm`), the same optimizer (scipy's
differential evolution, log10 space, a seeded Latin-hypercube start of ``--popsize``
members, ``--maxiter`` generations, no polishing, no early stop: exactly
``popsize * (maxiter + 1)`` cost evaluations each) and the same seed. Only the searched
gains differ, each controller searching its own gains within the bounds of :data:`SPACES`.
The rationale is in docs/tuning.md.

Usage::

    python tools/tune.py                      # tune all three, print the table
    python tools/tune.py --write              # ... and update configs/presets/bench.yaml
    python tools/tune.py --controllers pid --maxiter 2 --popsize 6   # a quick look
    python tools/tune.py --workers 2          # a generation's evaluations on 2 cores
    python tools/tune.py --executor dask --scheduler tcp://HOST:8786   # on a Dask cluster

A generation's cost evaluations go through the executor of ``hil sweep``
(hil.campaign.sweep.executors: the local process pool, or Dask), passed to scipy as its
map-like ``workers``; each evaluation runs the closed loop of hil.loop.closed_loop, the tick
``hil sim`` runs. The result does not depend on the executor or the number of workers.
"""

from __future__ import annotations

import argparse
import dataclasses
import datetime
import math
import re
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from hil.campaign.sweep.executors import EXECUTORS
from hil.controllers import ControllerError
from hil.controllers.registry import NAMES

REPO = Path(__file__).resolve().parent.parent
BENCH_YAML = REPO / "configs" / "presets" / "bench.yaml"
CONTROLLERS = NAMES  # hil/controllers/registry.py

# ------------------------------------------------------------------------ the search space
# (gain, axis index or None for a scalar, log10 low, log10 high). Units: Lambda, gamma 1/s;
# nu rad/s^2; phi rad/s; Gamma dimensionless weight (learning rate 1/Gamma); kappa 1/s;
# Kp N*m/rad, Ki N*m/(rad*s), Kd N*m*s/rad.
_SMC_AXIS = [("Lambda", -0.3, 2.0), ("gamma", -0.3, 2.3), ("nu", -3.0, 1.7), ("phi", -3.0, 0.3)]
_PID_AXIS = [("Kp", 3.0, 7.0), ("Ki", 1.0, 7.0), ("Kd", 2.0, 7.0)]


def _per_axis(spec: list[tuple[str, float, float]]) -> list[tuple[str, int | None, float, float]]:
    return [(name, ax, lo, hi) for ax in (0, 1) for name, lo, hi in spec]


SPACES: dict[str, list[tuple[str, int | None, float, float]]] = {
    "smc": _per_axis(_SMC_AXIS),
    "smc_rbf": _per_axis(_SMC_AXIS + [("Gamma", -6.0, 2.0)]) + [("kappa", None, -3.0, 1.0)],
    "pid": _per_axis(_PID_AXIS),
}

# What is fixed, the same for both SMCs (the bench's boundary layer; sigma-modification on
# the network; the paper's centres and width) and for PID (its defaults: D on the gyro,
# conditional anti-windup). No gravity feed-forward for anyone.
FIXED: dict[str, dict[str, Any]] = {
    "smc": {"switching": "sat"},
    "smc_rbf": {"switching": "sat", "weight_bound": "sigma", "b": 8.0,
                "centres": [-3.0, -2.0, -1.0, 0.0, 1.0, 2.0, 3.0]},
    "pid": {},
}


# ------------------------------------------------------------------------ the cost
@dataclass(frozen=True)
class CostSettings:
    """The cost's scenarios and weights (docs/tuning.md explains each choice).

    step_duration_s : the Eq. 16 step (at 2 s) cut to this length to save time.
    road_class, road_speed_kmh, road_duration_s, road_window_s : the road case and the
        window of its Eq. 17 mean absolute error.
    mu_ref_rad : mu_theta is counted in units of this (1 mrad).
    w_road : weight of mu_theta/mu_ref against the normalised step ITAE.
    w_tv : weight of the torque total variation (per tau_max per second).
    settle_penalty : added per axis whose step does not settle in the 2 % band.
    diverge_error_rad : |error| beyond this (or a NaN, or an end-stop hit) ends the run.
    """

    step_duration_s: float = 5.0
    road_class: str = "E"
    road_speed_kmh: float = 30.0
    road_duration_s: float = 5.0
    road_window_s: tuple[float, float] = (1.0, 5.0)
    mu_ref_rad: float = 1e-3
    w_road: float = 0.2
    w_tv: float = 0.02
    settle_penalty: float = 5.0
    diverge_error_rad: float = 1.0


DIVERGED_COST = 1e4  # above any completed run (completed runs are capped below it)
CAP_COMPLETED = 5e3


def joint_limits_nm(plant_params: Any) -> tuple[float, float]:
    """The actuators' joint torque limits (az, el) at q2 = 0, N*m: the clip of all three."""
    from plant import actuators, dynamics

    az = plant_params.actuator.az
    el = plant_params.actuator.el
    tau_az = az.gear_ratio * az.efficiency * az.motor_torque_max_nm
    k = dynamics.coefficients(plant_params)
    r0 = actuators.torque_arm(math, 0.0, k.la, k.lb, k.phi0)[0] if el.linkage else 1.0
    force = min(2.0 * math.pi * el.screw_efficiency * el.motor_torque_max_nm / el.lead_m,
                el.force_max_n) if el.linkage else el.screw_efficiency * el.motor_torque_max_nm
    return (float(tau_az), float(force * r0))


@dataclass
class Run:
    """Per-tick records of one closed-loop run (what the cost needs, nothing more)."""

    t_s: np.ndarray
    err_rad: np.ndarray  # (n, 2) reference minus inertial angle
    tau_cmd_nm: np.ndarray  # (n, 2)
    completed: bool
    end_stop_hits: int


def simulate(preset: Any, spec: Any, controller: str, seed: int = 0,
             diverge_error_rad: float = 1.0) -> Run:
    """The closed loop of hil.run.sim.run_offline (same plant, controller and tick order) kept
    in memory, stopped early when the error passes ``diverge_error_rad`` or goes NaN."""
    from hil.config import scenarios
    from hil.loop.closed_loop import ClosedLoop
    from hil.record.signals_file import INDEX
    from hil.run import factory

    ERR_AZ, ERR_EL = INDEX["err_az_rad"], INDEX["err_el_rad"]

    scenario = scenarios.build(spec, preset.dt_s)
    plant = factory.make_plant(preset, scenario, seed=seed)
    ctrl = factory.make_controller(preset, scenario, controller)
    ctrl.reset()
    dt = preset.dt_s
    loop = ClosedLoop(plant, ctrl, scenario.reference, dt)
    n = int(round(scenario.duration_s / dt))
    t_l: list[float] = []
    e_l: list[tuple[float, float]] = []
    u_l: list[tuple[float, float]] = []
    completed = True
    # the road scenarios start with the hull level (hil/config/scenarios.py rebases its
    # attitude), so the inertial angle error is the one hil.record.metrics scores
    for k in range(n):
        try:
            meas, tau = loop.control(k)
        except ControllerError:  # a non-finite torque: diverged
            completed = False
            break
        row = loop.record(k, meas, tau)
        e1, e2 = row[ERR_AZ], row[ERR_EL]
        t_l.append(k * dt)
        e_l.append((e1, e2))
        u_l.append((tau[0], tau[1]))
        if not (abs(e1) < diverge_error_rad and abs(e2) < diverge_error_rad) or not (
                math.isfinite(tau[0]) and math.isfinite(tau[1])):
            completed = False
            break
        loop.step(tau)
        if plant.end_stop_hits:
            completed = False
            break
    return Run(np.asarray(t_l), np.asarray(e_l).reshape(-1, 2), np.asarray(u_l).reshape(-1, 2),
               completed, plant.end_stop_hits)


def cost_from_runs(step: Run, road: Run, tau_max_nm: tuple[float, float],
                   cs: CostSettings, step_time_s: float = 2.0,
                   step_rad: tuple[float, float] = (0.2, 0.1)) -> dict[str, float]:
    """The tuning cost and its parts (see docs/tuning.md).

    J = sum over axes of  ITAE_i / (|step_i| * 1 s^2)            (step, Eq. 16)
                        + w_road * mu_theta_i / mu_ref            (road, Eq. 17)
                        + w_tv * TV_i / (tau_max_i * T_total)     (both runs)
                        + settle_penalty  if the step does not settle (2 % band)
    A run that diverges (|e| > diverge_error_rad, NaN, an end-stop hit) costs
    DIVERGED_COST + (1 - fraction of the two runs completed) * DIVERGED_COST.
    """
    total_s = cs.step_duration_s + cs.road_duration_s
    if not (step.completed and road.completed):
        done = (step.t_s[-1] if len(step.t_s) else 0.0) + (road.t_s[-1] if len(road.t_s) else 0.0)
        j = DIVERGED_COST * (2.0 - min(1.0, done / total_s))
        return {"J": j, "diverged": 1.0}
    dt = float(step.t_s[1] - step.t_s[0])
    parts: dict[str, float] = {"diverged": 0.0}
    j = 0.0
    for i, ax in enumerate(("az", "el")):
        after = step.t_s >= step_time_s
        t_rel = step.t_s[after] - step_time_s
        itae = float(np.sum(t_rel * np.abs(step.err_rad[after, i])) * dt) / abs(step_rad[i])
        band = 0.02 * abs(step_rad[i])
        outside = np.abs(step.err_rad[:, i]) > band
        settled = not bool(outside[-1]) and bool(after.any())
        sel = (road.t_s >= cs.road_window_s[0]) & (road.t_s <= cs.road_window_s[1])
        mu = float(np.mean(np.abs(road.err_rad[sel, i])))
        tv = float(np.sum(np.abs(np.diff(step.tau_cmd_nm[:, i])))
                   + np.sum(np.abs(np.diff(road.tau_cmd_nm[:, i]))))
        tv_n = tv / (tau_max_nm[i] * total_s)
        parts[f"itae_{ax}"] = itae
        parts[f"mu_{ax}_rad"] = mu
        parts[f"tv_{ax}_per_s"] = tv_n
        parts[f"settled_{ax}"] = float(settled)
        j += itae + cs.w_road * mu / cs.mu_ref_rad + cs.w_tv * tv_n
        if not settled:
            j += cs.settle_penalty
    parts["J"] = min(j, CAP_COMPLETED)
    return parts


# ------------------------------------------------------------------------ vector <-> gains
def gains_from_vector(controller: str, x_log10: np.ndarray,
                      tau_max_nm: tuple[float, float]) -> dict[str, Any]:
    """The gains mapping (as YAML holds it) of a point of ``SPACES[controller]``."""
    g: dict[str, Any] = dict(FIXED[controller])
    pairs: dict[str, list[float]] = {}
    for (name, ax, _, _), v in zip(SPACES[controller], x_log10, strict=True):
        val = float(10.0 ** v)
        if ax is None:
            g[name] = val
        else:
            pairs.setdefault(name, [0.0, 0.0])[ax] = val
    g.update(pairs)
    g["tau_max_nm"] = [tau_max_nm[0], tau_max_nm[1]]
    return g


class Objective:
    """Picklable cost of a log10 gain vector for one controller (for DE's workers)."""

    def __init__(self, controller: str, preset_name: str = "bench",
                 cs: CostSettings | None = None, seed: int = 0) -> None:
        self.controller = controller
        self.preset_name = preset_name
        self.cs = cs or CostSettings()
        self.seed = seed
        self._preset: Any = None

    def preset(self) -> Any:
        if self._preset is None:
            from hil.config.preset import load_preset

            self._preset = load_preset(self.preset_name)
        return self._preset

    def __getstate__(self) -> dict[str, Any]:
        d = dict(self.__dict__)
        d["_preset"] = None
        return d

    def evaluate_gains(self, gains: dict[str, Any]) -> dict[str, float]:
        from hil.config.scenarios import ScenarioSpec

        base = self.preset()
        preset = dataclasses.replace(base, controllers={**base.controllers,
                                                        self.controller: gains})
        cs = self.cs
        step = simulate(preset, ScenarioSpec("step", duration_s=cs.step_duration_s),
                        self.controller, self.seed, cs.diverge_error_rad)
        road = simulate(preset, ScenarioSpec("road", road_class=cs.road_class,
                                             speed_kmh=cs.road_speed_kmh,
                                             duration_s=cs.road_duration_s, seed=self.seed),
                        self.controller, self.seed, cs.diverge_error_rad)
        return cost_from_runs(step, road, joint_limits_nm(base.plant), cs)

    def __call__(self, x_log10: np.ndarray) -> float:
        gains = gains_from_vector(self.controller, np.asarray(x_log10),
                                  joint_limits_nm(self.preset().plant))
        return float(self.evaluate_gains(gains)["J"])


def tune(controller: str, *, maxiter: int, popsize: int, seed: int, workers: int = 1,
         cs: CostSettings | None = None, preset_name: str = "bench",
         executor: Any = None) -> dict[str, Any]:
    """Differential evolution over ``SPACES[controller]``; returns gains, cost and budget.

    The cost evaluations of a generation go through ``executor`` (a
    hil.campaign.sweep.executors.Executor: any map-like), or a local pool of ``workers``
    processes when it is None (1: in this process).
    """
    from scipy.optimize import differential_evolution
    from scipy.stats import qmc

    from hil.campaign.sweep.executors import LocalExecutor

    space = SPACES[controller]
    bounds = [(lo, hi) for _, _, lo, hi in space]
    lo = np.array([b[0] for b in bounds])
    hi = np.array([b[1] for b in bounds])
    # the same population size for every controller (scipy's popsize would scale it by the
    # dimension), drawn by a seeded Latin hypercube inside the controller's own box
    init = lo + qmc.LatinHypercube(d=len(space), seed=seed).random(popsize) * (hi - lo)
    obj = Objective(controller, preset_name, cs, seed=0)
    t0 = time.perf_counter()
    own = executor is None
    ex = LocalExecutor(workers) if own else executor
    ex.send_by_value(sys.modules[Objective.__module__])  # this script: workers cannot import it
    try:
        res = differential_evolution(
            obj, bounds, init=init, maxiter=maxiter, seed=seed, polish=False, tol=0.0,
            atol=0.0, mutation=(0.5, 1.0), recombination=0.7, updating="deferred",
            workers=ex.map,
        )
    finally:
        if own:
            ex.close()
    wall = time.perf_counter() - t0
    tau_max = joint_limits_nm(obj.preset().plant)
    gains = gains_from_vector(controller, res.x, tau_max)
    return {"controller": controller, "gains": gains, "x_log10": res.x.tolist(),
            "cost": float(res.fun), "parts": obj.evaluate_gains(gains), "nfev": int(res.nfev),
            "wall_s": wall}


# ------------------------------------------------------------------------ bench.yaml
def _round(v: Any) -> Any:
    if isinstance(v, float):
        return float(f"{v:.6g}")
    if isinstance(v, list):
        return [_round(x) for x in v]
    return v


def _yaml_value(v: Any) -> str:
    v = _round(v)
    if isinstance(v, list):
        return "[" + ", ".join(_yaml_value(x) for x in v) + "]"
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float) and v == int(v) and abs(v) < 1e15:
        return str(int(v))
    return repr(v) if isinstance(v, float) else str(v)


def controllers_yaml(results: list[dict[str, Any]], command: str) -> str:
    """The ``controllers:`` section, with the provenance comment."""
    stamp = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    lines = [f"# controllers: generated by tools/tune.py on {stamp}",
             f"#   command: {command}",
             "#   cost J (docs/tuning.md; lower is better): "
             + ", ".join(f"{r['controller']} {r['cost']:.4g}" if math.isfinite(r["cost"])
                         else f"{r['controller']} (not tuned by this command)"
                         for r in results),
             "controllers:"]
    for r in results:
        lines.append(f"  {r['controller']}:")
        for k, v in r["gains"].items():
            lines.append(f"    {k}: {_yaml_value(v)}")
    return "\n".join(lines) + "\n"


def write_bench_yaml(results: list[dict[str, Any]], command: str,
                     path: Path = BENCH_YAML) -> None:
    """Replace the ``controllers:`` block (and its generated comment) of bench.yaml, keeping
    the other sections; controllers not tuned in this call keep their current gains."""
    import yaml

    text = path.read_text(encoding="utf-8")
    current = (yaml.safe_load(text) or {}).get("controllers") or {}
    done = {r["controller"] for r in results}
    keep = [{"controller": c, "gains": g, "cost": float("nan")}
            for c, g in current.items() if c not in done]
    order = {c: i for i, c in enumerate(CONTROLLERS)}
    merged = sorted(results + keep, key=lambda r: order.get(r["controller"], 99))
    block = controllers_yaml(merged, command)
    # the generated comment (if any), "controllers:" and its indented lines; no DOTALL, so
    # the match stops at the next top-level key
    pattern = re.compile(r"(?m)^(?:# controllers: generated[^\n]*\n(?:#[^\n]*\n)*)?"
                         r"^controllers:[ \t]*\n(?:(?:[ \t]+[^\n]*)?\n)*")
    if pattern.search(text):
        new = pattern.sub(lambda _m: block, text, count=1)
    else:
        new = text.rstrip("\n") + "\n" + block
    from hil.config.preset import load_preset

    path.write_text(new, encoding="utf-8")
    load_preset(str(path))  # validate what was written


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter,
                                epilog="cost and rationale: docs/tuning.md")
    p.add_argument("--controllers", default=",".join(CONTROLLERS),
                   help="comma-separated subset of smc_rbf,smc,pid (default: all)")
    p.add_argument("--maxiter", type=int, default=20, help="DE generations (default: 20)")
    p.add_argument("--popsize", type=int, default=16,
                   help="DE population, the same for every controller (default: 16)")
    p.add_argument("--seed", type=int, default=1, help="optimizer seed (default: 1)")
    p.add_argument("--workers", type=int, default=1,
                   help="processes evaluating a generation (default: 1; results do not "
                   "depend on it)")
    p.add_argument("--executor", choices=EXECUTORS, default="local",
                   help="where a generation's evaluations run: local processes (default) "
                   "or a Dask cluster (hil sweep's executors)")
    p.add_argument("--scheduler", metavar="tcp://HOST:PORT", default=None,
                   help="Dask scheduler (default with --executor dask: a LocalCluster of "
                   "--workers processes)")
    p.add_argument("--write", action="store_true",
                   help="write the tuned gains into the controllers section of "
                   "configs/presets/bench.yaml")
    args = p.parse_args(argv)
    names = [c.strip() for c in args.controllers.split(",") if c.strip()]
    bad = [c for c in names if c not in CONTROLLERS]
    if bad:
        p.error(f"unknown controller {bad[0]!r} (expected smc_rbf, smc, pid)")
    from hil.campaign.sweep.executors import make_executor
    from hil.errors import HilError

    try:
        executor = make_executor(args.executor, scheduler=args.scheduler,
                                 workers=args.workers)
    except HilError as exc:
        p.error(str(exc))
    results = []
    with executor:
        for c in names:
            r = tune(c, maxiter=args.maxiter, popsize=args.popsize, seed=args.seed,
                     executor=executor)
            results.append(r)
            parts = ", ".join(f"{k} {v:.4g}" for k, v in r["parts"].items() if k != "J")
            print(f"{c}: J = {r['cost']:.4g} after {r['nfev']} evaluations, {r['wall_s']:.0f} "
                  f"s wall on {executor.describe()}\n  {parts}\n  gains: {r['gains']}",
                  flush=True)
    if args.write:
        cmd = "python tools/tune.py " + " ".join(argv if argv is not None else sys.argv[1:])
        write_bench_yaml(results, cmd.strip())
        print(f"written: {BENCH_YAML.relative_to(REPO)}")
    return 0


def git_commit() -> str:
    try:
        return subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=REPO,
                              capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


if __name__ == "__main__":
    sys.exit(main())
