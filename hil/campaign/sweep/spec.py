"""A campaign file (``hil sweep SPEC.yaml``): the factors and their levels, validated once.

::

    sweep: robustness                # name (default: the file's stem)
    description: ...
    chunk_size: 500                  # cases per chunk sent to a worker (default 500)
    engine: batched                  # batched (default) | scalar (the reference, slow)
    fixed:                           # one value for every case
      preset: bench
      scenario: road
      duration_s: 10
    grid:                            # every combination (written order, last fastest)
      controller: [pid, smc, smc_rbf]
      road_class: [D, E]
      speed_kmh: [20, 30]
      seed: {range: [0, 10]}         # 0 … 9 (also {range: [start, stop, step]})
      quantize_wire: [false, true]   # or {linspace: [a, b, n]} for numbers
    sample:                          # n random draws, seeded
      n: 100
      seed: 1
      factors:
        mismatch.inertia: {uniform: [0.8, 1.2]}
        mismatch.friction: {loguniform: [0.5, 2.0]}
        gyro_noise_scale: {choice: [0, 1, 2]}
        seed: {integers: [0, 1000000]}   # [low, high)

With both, every grid point is combined with every draw (``grid × sample``, e.g. each
controller on the same random plants: a paired comparison); with one, its cases. The
factors are those of :mod:`.cases`; a factor may be named in only one of fixed, grid and
sample. Draws are made factor by factor in the written order from
``numpy.random.default_rng(sample.seed)``, so adding a factor at the end keeps the others'.

Every error is one line naming the file and the key, as for every other configuration:
``configs/sweeps/x.yaml: grid.controller[2] must be one of smc_rbf, smc, pid, got 'lqr'``.
"""

from __future__ import annotations

import hashlib
import itertools
import math
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np

from hil.config import scenarios
from hil.config.files import check_keys, load_yaml, require_file
from hil.engine import ENGINES
from hil.errors import ConfigError, HilError
from hil.run import factory
from paramspec import param, validate

from .cases import FACTORS, Case, case_from_factors, check_factor, load_case_preset

__all__ = ["DISTRIBUTIONS", "MAX_CASES", "Sample", "SweepSpec", "load_spec"]

MAX_CASES = 5_000_000  # docs/sweep.md: about 540 B and 80 us per case to expand (measured)
#: what the message of a spec without factors says it needs
NEEDS = ("a sweep spec needs grid:, sample: or fixed: with at least one factor; "
         "configs/sweeps/smoke.yaml is one")
DEFAULT_CHUNK = 500


@dataclass(frozen=True)
class SpecOptions:
    """A campaign file's own keys (beside fixed:, grid: and sample:), declared once
    (paramspec: the checks, docs/parameters.md's table)."""

    sweep: str | None = param(None, kind="text", optional=True, none_doc="the file's stem",
                              doc="the campaign's name (no /)")
    description: str = param("", kind="text", doc="free text")
    chunk_size: int = param(DEFAULT_CHUNK, kind="integer", low=1,
                            doc="cases per chunk sent to a worker")
    engine: str = param("batched", kind="choice", choices=tuple(ENGINES),
                        doc="batched (the engine) or scalar (the reference, slow)")

    def __post_init__(self) -> None:
        validate(self)


@dataclass(frozen=True)
class SampleOptions:
    """``sample:``'s own keys (beside ``factors:``)."""

    n: int = param(kind="integer", low=1, doc="the number of draws")
    seed: int = param(0, kind="integer", low=0, doc="numpy.random.default_rng's seed")

    def __post_init__(self) -> None:
        validate(self, "sample")


#: the keys of a campaign file and of its sample: section
SPEC_KEYS = {*(f.name for f in fields(SpecOptions)), "fixed", "grid", "sample"}
SAMPLE_KEYS = {*(f.name for f in fields(SampleOptions)), "factors"}


def _pair(v: Any, what: str) -> tuple[float, float]:
    if (not isinstance(v, list) or len(v) != 2
            or any(isinstance(x, bool) or not isinstance(x, (int, float)) for x in v)):
        raise ValueError(f"must be {what}, got {v!r}")
    if not all(math.isfinite(x) for x in v):
        raise ValueError(f"must be {what} of finite numbers, got {v!r}")
    return float(v[0]), float(v[1])


def _uniform(v: Any) -> Callable[[np.random.Generator, int], list[Any]]:
    lo, hi = _pair(v, "[low, high]")
    if not lo <= hi or not math.isfinite(hi - lo):
        raise ValueError(f"must be [low, high] with low <= high (and high - low finite), "
                         f"got {v!r}")
    return lambda rng, n: rng.uniform(lo, hi, n).tolist()


def _loguniform(v: Any) -> Callable[[np.random.Generator, int], list[Any]]:
    lo, hi = _pair(v, "[low, high]")
    if not 0 < lo <= hi:
        raise ValueError(f"must be [low, high] with 0 < low <= high, got {v!r}")
    a, b = math.log(lo), math.log(hi)
    return lambda rng, n: np.exp(rng.uniform(a, b, n)).tolist()


def _normal(v: Any) -> Callable[[np.random.Generator, int], list[Any]]:
    mean, std = _pair(v, "[mean, std]")
    if not std >= 0:
        raise ValueError(f"must be [mean, std] with std >= 0, got {v!r}")
    return lambda rng, n: rng.normal(mean, std, n).tolist()


def _integers(v: Any) -> Callable[[np.random.Generator, int], list[Any]]:
    if not (isinstance(v, list) and len(v) == 2 and all(
            isinstance(x, int) and not isinstance(x, bool) for x in v) and v[0] < v[1]
            and -2**63 <= v[0] and v[1] <= 2**63 - 1):
        raise ValueError(f"must be [low, high) integers with low < high, both within int64, "
                         f"got {v!r}")
    return lambda rng, n: rng.integers(v[0], v[1], n).tolist()


def _choice(v: Any) -> Callable[[np.random.Generator, int], list[Any]]:
    if not isinstance(v, list) or not v:
        raise ValueError(f"must be a non-empty list of levels, got {v!r}")
    return lambda rng, n: [v[int(i)] for i in rng.integers(0, len(v), n)]


#: distribution name -> parser of its parameters into a draw(rng, n) -> values
DISTRIBUTIONS: dict[str, Callable[[Any], Callable[[np.random.Generator, int], list[Any]]]] = {
    "uniform": _uniform, "loguniform": _loguniform, "normal": _normal,
    "integers": _integers, "choice": _choice,
}


@dataclass(frozen=True)
class Sample:
    """``n`` draws of ``values[factor]`` (already drawn, validated)."""

    n: int
    seed: int
    values: dict[str, list[Any]]


@dataclass(frozen=True)
class SweepSpec:
    """A validated campaign file. :meth:`cases` expands it (the order is the result order)."""

    path: Path
    name: str
    description: str
    digest: str
    chunk_size: int
    engine: str
    fixed: dict[str, Any] = field(default_factory=dict)
    grid: dict[str, list[Any]] = field(default_factory=dict)
    sample: Sample | None = None

    @property
    def n_cases(self) -> int:
        n = math.prod(len(v) for v in self.grid.values())
        return n * (self.sample.n if self.sample is not None else 1)

    @property
    def varied(self) -> list[str]:
        """The factors that take more than one value."""
        out = [k for k, v in self.grid.items() if len(set(map(repr, v))) > 1]
        if self.sample is not None:
            out += [k for k, v in self.sample.values.items() if len(set(map(repr, v))) > 1]
        return out

    def points(self) -> list[dict[str, Any]]:
        """The factor values of every case, before resolution (fixed ⊕ grid ⊕ sample)."""
        return list(self.iter_points())

    def iter_points(self) -> Iterator[dict[str, Any]]:
        """:meth:`points` one at a time (a dry run need not hold them all)."""
        names = list(self.grid)
        n_draws = self.sample.n if self.sample is not None else 1
        for combo in itertools.product(*self.grid.values()):
            g = dict(zip(names, combo, strict=True))
            for i in range(n_draws):
                d = ({k: v[i] for k, v in self.sample.values.items()}
                     if self.sample is not None else {})
                yield {**self.fixed, **g, **d}

    def cases(self) -> list[Case]:
        """Every case, resolved (defaults, the preset's rate, the scenario's length)."""
        out = list(self.iter_cases())
        self.check_controllers(out)
        return out

    def iter_cases(self) -> Iterator[Case]:
        """:meth:`cases` one at a time, without :meth:`check_controllers`."""
        for i, point in enumerate(self.iter_points()):
            try:
                yield case_from_factors(i, point)
            except (ValueError, HilError) as exc:
                raise ConfigError(f"{self.path}: case {i} ({_describe(point)}): "
                                  f"{exc}") from None

    def check_controllers(self, cases: Iterable[Case]) -> None:
        """Build each (preset, rate, controller) once: bad gains fail here, not on a worker."""
        seen: set[tuple[str, float, str]] = set()
        for c in cases:
            key = (c.preset, c.rate_hz, c.controller)
            if key in seen:
                continue
            seen.add(key)
            preset = load_case_preset(c.preset, c.rate_hz)
            step = scenarios.build(scenarios.ScenarioSpec("step"), preset.dt_s)
            try:
                factory.make_controller(preset, step, c.controller)
            except HilError as exc:
                raise ConfigError(f"{self.path}: controller {c.controller} on preset "
                                  f"{c.preset}: {exc}") from None


def _describe(point: dict[str, Any]) -> str:
    return ", ".join(f"{k}={v}" for k, v in point.items()) or "all defaults"


def _err(path: Path, key: str, exc: BaseException) -> ConfigError:
    return ConfigError(f"{path}: {key} {exc}")


def _levels(path: Path, key: str, factor: str, v: Any) -> list[Any]:
    """A grid entry: a list of levels, one value, or {range: [...]} / {linspace: [...]}."""
    if isinstance(v, dict):
        if len(v) != 1 or next(iter(v)) not in ("range", "linspace"):
            raise ConfigError(f"{path}: {key} must be a list of levels, a value, "
                              f"{{range: [start, stop(, step)]}} or {{linspace: [a, b, n]}}, "
                              f"got {v!r}")
        kind, args = next(iter(v.items()))
        ok = isinstance(args, list) and all(
            isinstance(a, (int, float)) and not isinstance(a, bool) for a in args)
        if kind == "range":
            if (not ok or not 2 <= len(args) <= 3 or not all(isinstance(a, int) for a in args)
                    or args[2:] == [0]):
                raise ConfigError(f"{path}: {key}.range must be [start, stop(, step)] "
                                  f"integers, step not 0, got {args!r}")
            if len(range(*args)) > MAX_CASES:  # counted before it is built
                raise ConfigError(f"{path}: {key}.range has {len(range(*args))} levels, more "
                                  f"than a campaign's {MAX_CASES} cases")
            v = list(range(*args))
        else:
            if not ok or len(args) != 3 or not isinstance(args[2], int) or args[2] < 1:
                raise ConfigError(f"{path}: {key}.linspace must be [a, b, n] with n >= 1, "
                                  f"got {args!r}")
            if args[2] > MAX_CASES:
                raise ConfigError(f"{path}: {key}.linspace has {args[2]} levels, more than a "
                                  f"campaign's {MAX_CASES} cases")
            v = np.linspace(args[0], args[1], args[2]).tolist()
    elif not isinstance(v, list):
        v = [v]
    if not v:
        raise ConfigError(f"{path}: {key} must have at least one level, got []")
    out = []
    for i, x in enumerate(v):
        try:
            out.append(check_factor(factor, x))
        except ValueError as exc:
            raise _err(path, f"{key}[{i}]", exc) from None
    return out


def _factor_name(path: Path, where: str, name: Any, taken: dict[str, str]) -> str:
    check_keys({name: None}, FACTORS, where, path)  # the one unknown-key form
    if name in taken:
        raise ConfigError(f"{path}: {where}.{name} is already given in {taken[name]}")
    taken[name] = where
    return name


def _sample(path: Path, d: Any, taken: dict[str, str], grid_cases: int) -> Sample:
    """The ``sample:`` section; ``grid_cases`` (the grid's size) bounds ``n`` before any
    draw is made, so a huge ``n`` is refused without allocating it."""
    if not isinstance(d, dict):
        raise ConfigError(f"{path}: sample must be a mapping (n, seed, factors)")
    check_keys(d, SAMPLE_KEYS, "sample", path)
    try:
        opts = SampleOptions(n=d.get("n"), seed=d.get("seed", 0))
    except ValueError as exc:
        raise ConfigError(f"{path}: {exc}") from None
    n, seed = opts.n, opts.seed
    if n * grid_cases > MAX_CASES:
        times = f" x {grid_cases} grid points = {n * grid_cases} cases" if grid_cases > 1 else ""
        raise ConfigError(f"{path}: sample.n is {n}{times}, more than a campaign's {MAX_CASES} "
                          "cases (docs/sweep.md: split the campaign)")
    factors = d.get("factors") or {}
    if not isinstance(factors, dict) or not factors:
        raise ConfigError(f"{path}: sample.factors must map factors to distributions")
    rng = np.random.default_rng(seed)
    values: dict[str, list[Any]] = {}
    for name, dist in factors.items():
        key = f"sample.factors.{_factor_name(path, 'sample.factors', name, taken)}"
        if not isinstance(dist, dict) or len(dist) != 1 or next(iter(dist)) not in DISTRIBUTIONS:
            raise ConfigError(f"{path}: {key} must be one of {{uniform: [low, high]}}, "
                              f"{{loguniform: [low, high]}}, {{normal: [mean, std]}}, "
                              f"{{integers: [low, high]}}, {{choice: [levels]}}; got {dist!r}")
        kind, args = next(iter(dist.items()))
        try:
            draw = DISTRIBUTIONS[kind](args)
        except ValueError as exc:
            raise _err(path, f"{key}.{kind}", exc) from None
        try:
            drawn = draw(rng, n)
        except (ValueError, OverflowError) as exc:  # numpy's own refusal, as one line
            raise ConfigError(f"{path}: {key}.{kind}: cannot draw from {args!r}: {exc}") from None
        out = []
        for i, x in enumerate(drawn):
            try:
                out.append(check_factor(name, x))
            except ValueError as exc:
                raise ConfigError(f"{path}: {key}: draw {i} {exc}") from None
        values[name] = out
    return Sample(n, seed, values)


def load_spec(path_like: str | Path) -> SweepSpec:
    """Read and validate a campaign file; ``ConfigError`` naming the file and key."""
    path = require_file(Path(path_like), "sweep")
    data = load_yaml(path, empty=f"the file is empty ({NEEDS})")
    check_keys(data, SPEC_KEYS, "", path)
    try:
        own = {f.name for f in fields(SpecOptions)}
        opts = SpecOptions(**{k: v for k, v in data.items() if k in own})
    except ValueError as exc:
        raise ConfigError(f"{path}: {exc}") from None
    name = path.stem if opts.sweep is None else opts.sweep
    if not name or "/" in name:
        raise ConfigError(f"{path}: sweep must be a name (no /), got {name!r}")
    chunk, engine = opts.chunk_size, opts.engine
    taken: dict[str, str] = {}
    fixed: dict[str, Any] = {}
    fx = data.get("fixed") or {}
    if not isinstance(fx, dict):
        raise ConfigError(f"{path}: fixed must be a mapping of factor: value")
    for k, v in fx.items():
        _factor_name(path, "fixed", k, taken)
        try:
            fixed[k] = check_factor(k, v)
        except ValueError as exc:
            raise _err(path, f"fixed.{k}", exc) from None
    grid: dict[str, list[Any]] = {}
    gd = data.get("grid") or {}
    if not isinstance(gd, dict):
        raise ConfigError(f"{path}: grid must be a mapping of factor: levels")
    for k, v in gd.items():
        _factor_name(path, "grid", k, taken)
        grid[k] = _levels(path, f"grid.{k}", k, v)
    if not (fixed or grid or data.get("sample")):  # after the checks of what is given
        raise ConfigError(f"{path}: the spec has no factors ({NEEDS})")
    grid_cases = math.prod(len(v) for v in grid.values())
    if grid_cases > MAX_CASES:
        raise ConfigError(f"{path}: the grid expands to {grid_cases} cases, more than a "
                          f"campaign's {MAX_CASES} (docs/sweep.md: split the campaign)")
    sample = (_sample(path, data["sample"], taken, grid_cases)
              if data.get("sample") is not None else None)
    spec = SweepSpec(path=path, name=name, description=opts.description,
                     digest=hashlib.sha256(path.read_bytes()).hexdigest()[:16],
                     chunk_size=chunk, engine=engine, fixed=fixed, grid=grid, sample=sample)
    if spec.n_cases > MAX_CASES:
        raise ConfigError(f"{path}: the grid and sample expand to {spec.n_cases} cases, more "
                          f"than a campaign's {MAX_CASES} (docs/sweep.md: split the campaign)")
    for p in {x for x in [fixed.get("preset")] + grid.get("preset", []) if x is not None}:
        try:
            load_case_preset(p)
        except HilError as exc:
            where = "fixed.preset" if fixed.get("preset") == p else "grid.preset"
            raise ConfigError(f"{path}: {where}: {exc}") from None
    return spec
