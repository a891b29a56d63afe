"""The held-out evaluation: cases (controller, scenario, road, seed, mismatch) -> metrics rows.

The cases are a grid of factors (configs/sweeps/heldout.yaml: each factor a list of levels,
the cases their Cartesian product); :func:`run_cases` runs any list of them, each with
:func:`hil.run.sim.run_offline` on the preset named in the case, with the case's mismatch
on the plant and the preset's own DSP model in the controllers. Nothing here depends on how
the cases were chosen, so a sweep engine can run the same function on its own list.

The road seeds of this grid are never used by tools/tune.py (its training roads are
others: tests/hil/test_tuning.py checks it); the seed draws the road profile and the gyro
noise.

One row per case (SI units; ``None`` where a figure does not apply)::

    controller, scenario, road_class, speed_kmh, seed, mismatch,    the case
    mu_az_rad, mu_el_rad                Eq. 17 over the scenario's window (6-10 s)
    settling_az_s, settling_el_s        2 % band after the step (step only)
    overshoot_az, overshoot_el          fraction of the step (step only)
    peak_torque_az_nm, peak_torque_el_nm    largest |applied joint torque|
    at_limit_az_s, at_limit_el_s        time the commanded torque sat at the controller's
                                        limit tau_max_nm (its clip)
    end_stop_hits, completed
"""

from __future__ import annotations

import dataclasses
import functools
import itertools
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

REPO = Path(__file__).resolve().parents[2]
GRID_PATH = REPO / "configs" / "sweeps" / "heldout.yaml"
FACTORS = ("controller", "scenario", "road_class", "speed_kmh", "seed", "mismatch")
NOMINAL = "nominal"


@dataclass(frozen=True)
class Case:
    """One run of the evaluation. ``mismatch`` is a ``--mismatch`` text or "nominal"."""

    controller: str
    scenario: str = "road"
    road_class: str = "E"
    speed_kmh: float = 30.0
    seed: int = 0
    mismatch: str = NOMINAL
    preset: str = "bench"
    duration_s: float = 10.0

    def key(self) -> tuple[Any, ...]:
        return tuple(getattr(self, f) for f in FACTORS)


def load_grid(path: Path = GRID_PATH) -> dict[str, Any]:
    """The factors of a grid file (``factors:`` mapping factor -> levels), validated."""
    from hil.config.files import load_yaml
    from hil.errors import ConfigError

    data = load_yaml(path)
    factors = data.get("factors")
    if not isinstance(factors, dict) or not factors:
        raise ConfigError(f"{path}: factors must be a mapping of factor -> list of levels")
    unknown = sorted(set(factors) - set(FACTORS))
    if unknown:
        raise ConfigError(f"{path}: unknown factor factors.{unknown[0]} (expected one of: "
                          f"{', '.join(FACTORS)})")
    for name, levels in factors.items():
        if not isinstance(levels, list) or not levels:
            raise ConfigError(f"{path}: factors.{name} must be a non-empty list of levels")
    out = dict(factors)
    out["preset"] = data.get("preset", "bench")
    out["duration_s"] = float(data.get("duration_s", 10.0))
    return out


def grid_cases(grid: Mapping[str, Any], **fixed: Any) -> list[Case]:
    """The Cartesian product of the grid's factors (``fixed`` overrides a factor by one
    level), in the order the factors are listed."""
    names = [f for f in FACTORS if f in grid or f in fixed]
    levels = [[fixed[f]] if f in fixed else list(grid[f]) for f in names]
    common = {"preset": grid.get("preset", "bench"), "duration_s": grid.get("duration_s", 10.0)}
    out = []
    for combo in itertools.product(*levels):
        kw = dict(zip(names, combo, strict=True))
        if "speed_kmh" in kw:
            kw["speed_kmh"] = float(kw["speed_kmh"])
        out.append(Case(**kw, **common))
    return out


@functools.lru_cache(maxsize=8)
def preset_for(name: str, mismatch: str) -> Any:
    """The preset ``name`` with ``mismatch`` (a ``--mismatch`` text or "nominal"); cached."""
    from hil.config.preset import load_preset, with_mismatch

    return with_mismatch(load_preset(name), None if mismatch == NOMINAL else mismatch)


def scenario_of(case: Case, dt_s: float) -> Any:
    from hil.config import scenarios

    spec = scenarios.ScenarioSpec(case.scenario, road_class=case.road_class,
                                  speed_kmh=case.speed_kmh, seed=case.seed,
                                  duration_s=case.duration_s)
    return scenarios.build(spec, dt_s)


def run_case(case: Case) -> dict[str, Any]:
    """Run one case offline and return its metrics row (module docstring)."""
    from hil.run import sim

    preset = preset_for(case.preset, case.mismatch)
    res = sim.run_offline(preset, scenario_of(case, preset.dt_s), case.controller, None,
                          seed=case.seed)
    m = res.summary["metrics"]
    lim = preset.controllers.get(case.controller, {}).get("tau_max_nm")
    row: dict[str, Any] = dict(zip(FACTORS, case.key(), strict=True))
    for i, ax in enumerate(("az", "el")):
        a = m[ax]
        row[f"mu_{ax}_rad"] = a["mean_abs_error_rad"]
        row[f"settling_{ax}_s"] = a["settling_time_s"]
        row[f"overshoot_{ax}"] = a["overshoot"]
        row[f"peak_torque_{ax}_nm"] = a["peak_torque_nm"]
        row[f"at_limit_{ax}_s"] = time_at_limit_s(res.signals[f"tau_cmd_{ax}_nm"],
                                                  None if lim is None else _axis(lim, i),
                                                  preset.dt_s)
    row["end_stop_hits"] = res.summary["plant"]["end_stop_hits"]
    row["completed"] = not any(m[ax]["diverged"] for ax in ("az", "el"))
    return row


def _axis(v: Any, i: int) -> float:
    return float(v[i]) if isinstance(v, (list, tuple)) else float(v)


def time_at_limit_s(tau_cmd_nm: np.ndarray, limit_nm: float | None, dt_s: float) -> float:
    """Time the command sat at ±limit (within 1e-9 relative), s; 0 without a limit."""
    if limit_nm is None or not math.isfinite(limit_nm):
        return 0.0
    return float(np.count_nonzero(np.abs(tau_cmd_nm) >= limit_nm * (1 - 1e-9)) * dt_s)


def run_cases(cases: Sequence[Case], workers: int = 2) -> list[dict[str, Any]]:
    """Every case's row, in the order of ``cases``; ``workers`` processes (fork) share them."""
    if workers <= 1 or len(cases) <= 1:
        return [run_case(c) for c in cases]
    import multiprocessing

    with multiprocessing.get_context("fork").Pool(workers) as pool:
        return pool.map(run_case, cases, chunksize=max(1, len(cases) // (8 * workers)))


# ------------------------------------------------------------------------------ summaries
def stats(rows: Iterable[Mapping[str, Any]], key: str) -> tuple[float, float, int]:
    """(mean, sample standard deviation, n) of ``key`` over ``rows`` (NaN without data;
    a row whose run diverged counts as +inf)."""
    vals = [math.inf if r[key] is None else float(r[key]) for r in rows]
    if not vals:
        return math.nan, math.nan, 0
    arr = np.array(vals)
    sd = float(np.std(arr, ddof=1)) if len(arr) > 1 else 0.0
    return float(np.mean(arr)), sd, len(arr)


def select(rows: Iterable[Mapping[str, Any]], **where: Any) -> list[Mapping[str, Any]]:
    """The rows whose factors equal ``where`` (e.g. controller="pid", mismatch="nominal")."""
    return [r for r in rows if all(r[k] == v for k, v in where.items())]


def ablation_is_identical(preset_name: str = "bench") -> bool:
    """True when the preset's plain ``smc`` has exactly smc_rbf's sliding-mode gains (the
    network ablation compares the same gains, network on vs off)."""
    from hil.config.preset import load_preset
    from hil.controllers import gains_from_dict

    p = load_preset(preset_name)
    rbf = gains_from_dict("smc_rbf", p.controllers.get("smc_rbf", {}))
    smc = gains_from_dict("smc", p.controllers.get("smc", {}))
    return all(getattr(rbf, f.name) == getattr(smc, f.name) for f in dataclasses.fields(smc))
