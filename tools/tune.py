"""Tune the bench controllers with one procedure and the same budget per dimension.

Every controller gets the same cost (:func:`cost_from_runs`) on the same **training** roads
and seeds (:class:`CostSettings`; disjoint from the held-out cases of
configs/sweeps/heldout.yaml, a test checks it), the same torque limits (the actuators' joint
limits, :func:`joint_limits_nm`), the same optimizer (scipy's differential evolution, log10
space, a seeded Latin-hypercube start of ``--pop-per-dim`` members per searched dimension,
``--maxiter`` generations, no polishing, no early stop: exactly
``pop_per_dim * dims * (maxiter + 1)`` cost evaluations each, the same number per
dimension) and the same seed. Only the searched gains differ, each controller searching
its own gains within the bounds of :data:`SPACES`. Plain ``smc`` is not tuned: it is the
ablation of ``smc_rbf`` and gets its gains with the network off. The rationale is in
docs/tuning.md.

Usage::

    python tools/tune.py --workers 2          # tune smc_rbf_paper, smc_rbf, pid; print
    python tools/tune.py --workers 2 --write  # ... and update configs/presets/bench.yaml
    python tools/tune.py --controllers pid --maxiter 2 --pop-per-dim 1   # a quick look
    python tools/tune.py --controllers mypd:PdController   # one of your own with a tune_space
    python tools/tune.py --executor dask --scheduler tcp://HOST:8786   # on a Dask cluster

A generation is evaluated as one population (scipy's ``vectorized``): its candidates are
split into one chunk per worker of ``hil sweep``'s executor (hil.engine.executors: the local
process pool, or Dask). A law with a C port runs each chunk as one batch on the engine: the
DSP kit's law in its host build, each candidate's gains written into its own context at
run time (hil.engine.traces.simulate_batch; no kit build per candidate), the code the DSP
runs. A law without one (or ``--dsp-impl python``) runs each candidate's Python class on
the scalar loop of ``hil sim`` (hil.engine.traces.simulate), said once per controller. The
result does not depend on the executor or the number of workers.
"""

from __future__ import annotations

import argparse
import dataclasses
import functools
import math
import re
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from hil.controllers.registry import NAMES
from hil.engine.executors import EXECUTORS
from hil.engine.traces import Run, simulate, simulate_batch

REPO = Path(__file__).resolve().parent.parent
BENCH_YAML = REPO / "configs" / "presets" / "bench.yaml"
TUNED = ("smc_rbf_paper", "smc_rbf", "pid")  # smc: smc_rbf's gains, network off
CONTROLLERS = NAMES  # hil/controllers/registry.py
COMPENSATION_FRAC = 0.3  # the network's output bound = the PID's integral clamp, × tau_max

# ------------------------------------------------------------------------ the search space
# (gain, axis index or None for a scalar, log10 low, log10 high). Units: Lambda, gamma 1/s;
# nu rad/s^2; phi rad/s; Gamma dimensionless weight (learning rate 1/Gamma); kappa 1/s;
# adapt_time_s, Ti s; Kd_M (= Kd / M(0)), Kp_Kd (= Kp / Kd) 1/s.
# The PID is searched in the sliding-mode law's own coordinates: inside its boundary layer
# the SMC is the PD Kd = M·(γ + ν/φ), Kp = Kd·Λ, so the PID's Kd/M(0) spans γ's box and its
# Kp/Kd spans Λ's (M(0) of the DSP's nominal model), and its integral time Ti = Kp/Ki spans
# the network's adaptation time T_a (0.03 ... 3 s): the same linear loops are reachable by
# both, and both have real integral action. (Searched in N·m units over four decades, the
# PID's DE found a point costing 1.08 where smc_rbf's own linear gains cost it 0.90.)
_SMC_AXIS = [("Lambda", -0.3, 2.0), ("gamma", -0.3, 2.3), ("nu", -3.0, 1.7), ("phi", -3.0, 0.3)]
_INTEGRAL_S = (-1.5, 0.5)  # log10 of 0.03 ... 3 s
_PID_AXIS = [("Kp_Kd", -0.3, 2.0), ("Kd_M", -0.3, 2.3), ("Ti", *_INTEGRAL_S)]


def _per_axis(spec: list[tuple[str, float, float]]) -> list[tuple[str, int | None, float, float]]:
    return [(name, ax, lo, hi) for ax in (0, 1) for name, lo, hi in spec]


SPACES: dict[str, list[tuple[str, int | None, float, float]]] = {
    "smc_rbf_paper": _per_axis(_SMC_AXIS + [("Gamma", -6.0, 2.0)])
    + [("kappa", None, -3.0, 1.0)],
    "smc_rbf": _per_axis(_SMC_AXIS + [("adapt_time_s", *_INTEGRAL_S)]),
    "pid": _per_axis(_PID_AXIS),
}

# What is fixed: the same boundary layer for both SMCs; the paper's network with its centres
# and width and sigma-modification; the redesigned network's input scaling, centres and
# width (hil/controllers/smc_rbf.py); the PID's D on the gyro and conditional anti-windup.
# The network's output bound and the PID's integral clamp are the same 0.3·tau_max (set in
# gains_from_vector). No gravity or friction feed-forward for anyone.
FIXED: dict[str, dict[str, Any]] = {
    "smc_rbf_paper": {"switching": "sat", "weight_bound": "sigma", "b": 8.0,
                      "centres": [-3.0, -2.0, -1.0, 0.0, 1.0, 2.0, 3.0]},
    "smc_rbf": {"switching": "sat"},
    "pid": {"anti_windup": "conditional"},
}
SMC_KEYS = ("switching", "Lambda", "gamma", "nu", "phi", "tau_max_nm")  # the ablation's gains


def space_of(controller: str) -> list[tuple[str, int | None, float, float]]:
    """:data:`SPACES` of a built-in; an outside controller's ``tune_space`` (its class
    declares it, hil/controllers/plugins.py checks it). ``ValueError``, one line, if none."""
    from hil.controllers import registry

    space = SPACES.get(controller) or list(registry.resolve(controller).tune_space)
    if not space:
        raise ValueError(f"{controller}: not tuned here (smc: smc_rbf's gains, network off; "
                         "a class from outside declares a tune_space, docs/controllers.md)")
    return space


# ------------------------------------------------------------------------ the cost
@dataclass(frozen=True)
class CostSettings:
    """The cost's scenarios and weights (docs/tuning.md explains each choice).

    step_duration_s : the Eq. 16 step (at 2 s) cut to this length to save time.
    road_cases : the **training** roads, (class, km/h, seed); the seed draws the profile and
        the gyro noise. Disjoint from the held-out set (configs/sweeps/heldout.yaml).
    road_duration_s, road_window_s : length of each road run and the window of its Eq. 17
        mean absolute error (averaged over the training roads).
    mu_ref_rad : mu_theta is counted in units of this (1 mrad).
    w_road : weight of mu_theta/mu_ref against the normalised step ITAE.
    w_tv : weight of the torque total variation (per tau_max per second).
    settle_penalty : added per axis whose step does not settle in the 2 % band.
    diverge_error_rad : |error| beyond this (or a NaN, or an end-stop hit) ends the run.
    """

    step_duration_s: float = 5.0
    road_cases: tuple[tuple[str, float, int], ...] = (("D", 20.0, 100), ("E", 30.0, 101))
    road_duration_s: float = 5.0
    road_window_s: tuple[float, float] = (1.0, 5.0)
    mu_ref_rad: float = 1e-3
    w_road: float = 1.0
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


def cost_from_runs(step: Run, roads: list[Run], tau_max_nm: tuple[float, float],
                   cs: CostSettings, step_time_s: float = 2.0,
                   step_rad: tuple[float, float] = (0.2, 0.1)) -> dict[str, float]:
    """The tuning cost and its parts (see docs/tuning.md).

    J = sum over axes of  ITAE_i / (|step_i| * 1 s^2)            (step, Eq. 16)
                        + w_road * mean over roads of mu_theta_i / mu_ref   (Eq. 17)
                        + w_tv * TV_i / (tau_max_i * T_total)     (all runs)
                        + settle_penalty  if the step does not settle (2 % band)
    A run that diverges (|e| > diverge_error_rad, NaN, an end-stop hit) costs
    DIVERGED_COST + (1 - fraction of the runs' time completed) * DIVERGED_COST.
    """
    runs = [step, *roads]
    total_s = cs.step_duration_s + cs.road_duration_s * len(roads)
    if not all(r.completed for r in runs):
        done = sum(r.t_s[-1] if len(r.t_s) else 0.0 for r in runs)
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
        mus = []
        for road in roads:
            sel = (road.t_s >= cs.road_window_s[0]) & (road.t_s <= cs.road_window_s[1])
            mus.append(float(np.mean(np.abs(road.err_rad[sel, i]))))
        mu = float(np.mean(mus))
        tv = sum(float(np.sum(np.abs(np.diff(r.tau_cmd_nm[:, i])))) for r in runs)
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
def gains_from_vector(controller: str, x_log10: np.ndarray, tau_max_nm: tuple[float, float],
                      inertia_kg_m2: tuple[float, float] = (1.0, 1.0)) -> dict[str, Any]:
    """The gains mapping (as YAML holds it) of a point of ``SPACES[controller]``.

    The PID's (Kp/Kd, Kd/M, Ti) become Kd = M·(Kd/M), Kp = Kd·(Kp/Kd), Ki = Kp/Ti with M
    the nominal ``inertia_kg_m2`` (M11(0), M22); the network's output bound (smc_rbf) and
    the PID's integral clamp are both COMPENSATION_FRAC·tau_max.
    """
    g: dict[str, Any] = dict(FIXED.get(controller, {}))
    pairs: dict[str, list[float]] = {}
    for (name, ax, _, _), v in zip(space_of(controller), x_log10, strict=True):
        val = float(10.0 ** v)
        if ax is None:
            g[name] = val
        else:
            pairs.setdefault(name, [0.0, 0.0])[ax] = val
    if controller == "pid":
        kd = [inertia_kg_m2[i] * pairs["Kd_M"][i] for i in (0, 1)]
        kp = [kd[i] * pairs["Kp_Kd"][i] for i in (0, 1)]
        ki = [kp[i] / pairs["Ti"][i] for i in (0, 1)]
        pairs = {"Kp": kp, "Ki": ki, "Kd": kd}
    g.update(pairs)
    comp = [COMPENSATION_FRAC * tau_max_nm[0], COMPENSATION_FRAC * tau_max_nm[1]]
    if controller == "pid":
        g["integral_max_nm"] = comp
    elif controller == "smc_rbf":
        g["output_max_nm"] = comp
    from hil.controllers import registry

    if "tau_max_nm" in getattr(registry.resolve(controller).gains, "__dataclass_fields__", ()):
        g["tau_max_nm"] = [tau_max_nm[0], tau_max_nm[1]]  # every built-in's, and outside ones'
    return g


def ablation_gains(smc_rbf_gains: dict[str, Any]) -> dict[str, Any]:
    """Plain SMC's gains: smc_rbf's, without the network (the ablation, identical gains)."""
    return {k: v for k, v in smc_rbf_gains.items() if k in SMC_KEYS}


IMPLS = ("c", "python")  # the law's C port (batched) or its Python class (the spec)
RUNS = {"c": "its C port (the DSP kit's host build), one batch per worker",
        "python": "its Python class on hil sim's scalar loop, one by one"}


def default_impl(controller: str) -> str:
    """"c" for a law with a C port (the registry's ``c_port``), else "python"."""
    from hil.engine.kit_law import has_c_port

    return "c" if has_c_port(controller) else "python"


class Objective:
    """Picklable cost of log10 gain vectors for one controller (:meth:`costs`, for DE's
    workers), on the law's C port (``impl`` "c", the default where it has one) or its
    Python class ("python")."""

    def __init__(self, controller: str, preset_name: str = "bench",
                 cs: CostSettings | None = None, seed: int = 0, impl: str | None = None
                 ) -> None:
        self.controller = controller
        self.preset_name = preset_name
        self.cs = cs or CostSettings()
        self.seed = seed
        self.impl = impl or default_impl(controller)
        if self.impl not in IMPLS or (self.impl == "c" and default_impl(controller) != "c"):
            raise ValueError(f"{controller}: --dsp-impl {self.impl} is not available (it has "
                             f"{default_impl(controller)})")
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

    def _runs(self, gains: list[dict[str, Any]], spec: Any, seed: int) -> list[Run]:
        """One run of ``spec`` per gains mapping: a batch of the C port, or the Python law
        one by one."""
        base = self.preset()
        if self.impl == "c":
            from hil.controllers import gains_from_dict

            sets = [gains_from_dict(self.controller, g) for g in gains]
            return simulate_batch(base, spec, self.controller, sets, seed,
                                  self.cs.diverge_error_rad)
        return [simulate(dataclasses.replace(base, controllers={**base.controllers,
                                                                self.controller: g}),
                         spec, self.controller, seed, self.cs.diverge_error_rad)
                for g in gains]

    def evaluate_many(self, gains: list[dict[str, Any]]) -> list[dict[str, float]]:
        """The cost and its parts of each gains mapping; the roads are driven only by the
        sets whose step completed (a diverged step costs what it costs already)."""
        from hil.config.scenarios import ScenarioSpec

        cs = self.cs
        step_seed = cs.road_cases[0][2]  # the gyro noise of the step: a training seed too
        steps = self._runs(gains, ScenarioSpec("step", duration_s=cs.step_duration_s,
                                               seed=step_seed), step_seed)
        going = [i for i, s in enumerate(steps) if s.completed]
        none = Run(np.zeros(0), np.zeros((0, 2)), np.zeros((0, 2)), False, 0)
        roads: list[list[Run]] = [[none] * len(cs.road_cases) for _ in gains]
        for j, (cls, kmh, seed) in enumerate(cs.road_cases if going else ()):
            spec = ScenarioSpec("road", road_class=cls, speed_kmh=kmh,
                                duration_s=cs.road_duration_s, seed=seed)
            for i, run in zip(going, self._runs([gains[i] for i in going], spec, seed),
                              strict=True):
                roads[i][j] = run
        lim = joint_limits_nm(self.preset().plant)
        return [cost_from_runs(s, r, lim, cs) for s, r in zip(steps, roads, strict=True)]

    def evaluate_gains(self, gains: dict[str, Any]) -> dict[str, float]:
        return self.evaluate_many([gains])[0]

    def costs(self, xs: list[np.ndarray]) -> list[float]:
        """J of each log10 gain vector of ``xs`` (one batch on the C port)."""
        p = self.preset()
        lim, m0 = joint_limits_nm(p.plant), p.model.inertia_at_zero()
        gains = [gains_from_vector(self.controller, np.asarray(x), lim, m0) for x in xs]
        return [float(r["J"]) for r in self.evaluate_many(gains)]


def population_costs(obj: Objective, executor: Any, x: np.ndarray) -> np.ndarray:
    """DE's vectorized cost of the (dims, S) candidates ``x``: one contiguous chunk per
    worker of ``executor``, each one :meth:`Objective.costs` call, J in order."""
    xs = list(np.asarray(x).reshape(x.shape[0], -1).T)
    parts = np.array_split(np.arange(len(xs)), max(1, min(executor.workers, len(xs))))
    chunks = [[xs[i] for i in idx] for idx in parts if len(idx)]
    return np.array([j for c in executor.map(obj.costs, chunks) for j in c])


def tune(controller: str, *, maxiter: int, pop_per_dim: int, seed: int, workers: int = 1,
         cs: CostSettings | None = None, preset_name: str = "bench",
         executor: Any = None, impl: str | None = None) -> dict[str, Any]:
    """Differential evolution over ``SPACES[controller]`` with ``pop_per_dim`` members per
    dimension; returns gains, cost, budget and ``impl`` (the law's code that ran: "c" or
    "python", :class:`Objective`).

    A generation's candidates go through ``executor`` (a hil.engine.executors.Executor),
    or a local pool of ``workers`` processes when it is None (1: in this process), one
    chunk per worker (:func:`population_costs`).
    """
    from scipy.optimize import differential_evolution
    from scipy.stats import qmc

    from hil.engine.executors import LocalExecutor

    space = space_of(controller)
    bounds = [(lo, hi) for _, _, lo, hi in space]
    lo = np.array([b[0] for b in bounds])
    hi = np.array([b[1] for b in bounds])
    # the same population per dimension for every controller, drawn by a seeded Latin
    # hypercube inside the controller's own box
    popsize = pop_per_dim * len(space)
    init = lo + qmc.LatinHypercube(d=len(space), seed=seed).random(popsize) * (hi - lo)
    obj = Objective(controller, preset_name, cs, seed=0, impl=impl)
    t0 = time.perf_counter()
    own = executor is None
    ex = LocalExecutor(workers) if own else executor
    ex.send_by_value(sys.modules[Objective.__module__])  # this script: workers cannot import it
    try:
        res = differential_evolution(
            functools.partial(population_costs, obj, ex), bounds, init=init, maxiter=maxiter,
            seed=seed, polish=False, tol=0.0, atol=0.0, mutation=(0.5, 1.0), recombination=0.7,
            updating="deferred", vectorized=True)
    finally:
        if own:
            ex.close()
    wall = time.perf_counter() - t0
    tau_max = joint_limits_nm(obj.preset().plant)
    gains = gains_from_vector(controller, res.x, tau_max, obj.preset().model.inertia_at_zero())
    return {"controller": controller, "gains": gains, "x_log10": res.x.tolist(),
            "cost": float(res.fun), "parts": obj.evaluate_gains(gains),
            "nfev": int(res.nfev) * popsize,  # vectorized: nfev counts calls of a population
            "dims": len(space), "wall_s": wall, "impl": obj.impl}


# ------------------------------------------------------------------------ bench.yaml
def write_bench_yaml(results: list[dict[str, Any]], command: str,
                     path: Path = BENCH_YAML) -> None:
    """Replace the ``controllers:`` block (and its generated comment) of bench.yaml, keeping
    the other sections; controllers not tuned in this call keep their current gains."""
    from hil.config.files import load_yaml

    text = path.read_text(encoding="utf-8")
    current = load_yaml(path).get("controllers") or {}  # a duplicate key refused, as on load
    rbf = next((r for r in results if r["controller"] == "smc_rbf"), None)
    if rbf is not None:  # the ablation: smc_rbf's gains with the network off
        results = [r for r in results if r["controller"] != "smc"] + [
            {"controller": "smc", "gains": ablation_gains(rbf["gains"]), "cost": float("nan"),
             "note": "smc_rbf's gains, network off"}]
    done = {r["controller"] for r in results}
    keep = [{"controller": c, "gains": g, "cost": float("nan")}
            for c, g in current.items() if c not in done]
    order = {c: i for i, c in enumerate(CONTROLLERS)}
    merged = sorted(results + keep, key=lambda r: order.get(r["controller"], 99))
    block = _tune_yaml().controllers_yaml(merged, command)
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


def _tune_yaml() -> Any:
    """tools/tune_yaml.py (the section's text), loaded by path: tools/ is not a package."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("tune_yaml", Path(__file__).with_name(
        "tune_yaml.py"))
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter,
                                epilog="cost and rationale: docs/tuning.md")
    p.add_argument("--controllers", default=",".join(TUNED),
                   help=f"comma-separated subset of {','.join(TUNED)} (default: all; smc is "
                   "written as smc_rbf's gains with the network off); or module:Class / an "
                   "entry point whose class has a tune_space (docs/controllers.md)")
    p.add_argument("--maxiter", type=int, default=12, help="DE generations (default: 12)")
    p.add_argument("--pop-per-dim", type=int, default=2, help="DE population per searched "
                   "dimension, the same for every controller (default: 2)")
    p.add_argument("--seed", type=int, default=1, help="optimizer seed (default: 1)")
    p.add_argument("--workers", type=int, default=1, help="processes evaluating a "
                   "generation (default: 1; results do not depend on it)")
    p.add_argument("--executor", choices=EXECUTORS, default="local",
                   help="where a generation's evaluations run: local processes (default) "
                   "or a Dask cluster (hil sweep's executors)")
    p.add_argument("--scheduler", metavar="tcp://HOST:PORT", default=None,
                   help="Dask scheduler (default with --executor dask: a LocalCluster of "
                   "--workers processes)")
    p.add_argument("--dsp-impl", choices=IMPLS, default=None, help="the law's code the "
                   "candidates run: c (its C port, the default where it has one) or python")
    p.add_argument("--write", action="store_true", help="write the tuned gains into the "
                   "controllers section of configs/presets/bench.yaml")
    args = p.parse_args(argv)
    names = [c.strip() for c in args.controllers.split(",") if c.strip()]
    for c in names:  # one line and exit 2, as the hil commands refuse
        try:
            if space_of(c) and args.write and c not in TUNED:
                raise ValueError(f"{c}: --write writes the built-ins only (put its printed "
                                 "gains in a preset of your own)")
            Objective(c, impl=args.dsp_impl)  # a law without a C port refuses c
        except ValueError as exc:
            print(f"tune.py: error: --controllers {exc}", file=sys.stderr)
            return 2
    from hil.engine.executors import make_executor
    from hil.errors import HilError

    try:
        executor = make_executor(args.executor, scheduler=args.scheduler,
                                 workers=args.workers)
    except HilError as exc:
        p.error(str(exc))
    results = []
    with executor:
        for c in names:
            impl = Objective(c, impl=args.dsp_impl).impl
            print(f"{c}: candidates run {RUNS[impl]}" + (
                " (no C port)" if default_impl(c) == "python" else ""), flush=True)
            r = tune(c, maxiter=args.maxiter, pop_per_dim=args.pop_per_dim, seed=args.seed,
                     executor=executor, impl=impl)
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


if __name__ == "__main__":
    sys.exit(main())
