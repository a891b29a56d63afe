"""One case of a sweep: the value of every factor, its key, and the pieces of its run.

A :class:`Case` is plain data (strings and numbers, no arrays), small enough to ship to a
worker; everything heavy (the road, the plant, the controller) is built where the case
runs. Its :attr:`Case.key` is a hash of every factor and of the contents of the files it
reads (preset, replayed excitation), so ``hil sweep --resume`` can tell a finished case
from a changed one.

The factors (spec keys, also the result columns), with their defaults:

========================  ==========  =====================================================
factor                    default     meaning
========================  ==========  =====================================================
controller                smc_rbf     a built-in, entry-point or module:Class name
                                      (hil/controllers/registry.py)
preset                    bench       configs/presets/ name or YAML path
scenario                  step        a registered scenario: step | road | replay
                                      (hil/config/scenarios/)
road_class                D           ISO 8608 class A-H (road)
speed_kmh                 20          vehicle speed, km/h (road)
excitation                -           hull-motion CSV (replay)
excitation_scale          1           scale of the replayed hull motion
seed                      0           road seed and gyro-noise seed (as ``hil sim --seed``)
rate_hz                   preset's    loop (and plant) rate, Hz
duration_s                scenario's  run length, s (10 s; a replay: its file's length)
quantize_wire             false       round measurements and commands as the CAN frames do
gyro_noise_scale          1           times the preset's gyro noise (0 = ideal gyros)
mismatch                  preset's    a ``--mismatch`` text (``inertia=1.3,friction=2``) or
                                      ``nominal``; default: the preset's ``mismatch:``
mismatch.inertia ...      1           one factor of hil/config/mismatch.py, multiplying the
                                      text's (inertia, friction, unbalance, lag, gyro_bias)
plant_fmu                 -           an FMU as the plant (``--plant-fmu``; runs on the
                                      scalar loop: hil/engine/fmu_plant.py)
plant_map                 -           its ``--plant-map`` YAML
========================  ==========  =====================================================

The rows after ``scenario`` up to ``seed`` are the scenarios' fields that are factors
(:data:`SCENARIO_FIELDS`, from each scenario's module in hil/config/scenarios/): a new
scenario's factors join them where it is registered.

The mismatch is :mod:`hil.config.mismatch`'s, as ``hil sim --mismatch`` applies it: it
changes the simulated plant (the truth) and never the controllers' model (the preset's
``model:``, hil/config/model.py). The ``mismatch`` text replaces the preset's own section
as ``--mismatch`` does; the ``mismatch.<key>`` factors (numbers, for sampling) multiply
the factor of the same key on top of it. So ``mismatch: inertia=1.3`` with
``mismatch.inertia: 1.1`` is an inertia factor of 1.43.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any

from hil.config import scenarios
from hil.config.mismatch import MISMATCH_KEYS, Mismatch, apply_mismatch, parse_mismatch
from hil.config.plausibility import check_plant
from hil.config.preset import Preset, load_preset
from hil.config.scenarios import checks
from hil.controllers import registry
from hil.engine.fmu_plant import check_fmu_factors
from hil.errors import ConfigError
from plant.params import PlantParams

__all__ = ["FACTORS", "MISMATCH_KEYS", "Case", "case_from_factors", "check_factor",
           "load_case_preset", "sensor_scaled_params"]

#: the scenarios' fields that are sweep factors (hil/config/scenarios/), at import
SCENARIO_FIELDS = tuple(f for f in scenarios.fields() if f.factor is not None)


def _controller(v: Any) -> str:
    """A controller name that resolves (hil/controllers/registry.py: a built-in, an entry
    point or module:Class)."""
    if not isinstance(v, str):
        raise ValueError(f"must be a controller name, got {v!r}")
    try:
        registry.resolve(v)
    except registry.ControllerLookupError as exc:
        raise ValueError(f"must be a controller that resolves, got {v!r}: "
                         f"{exc.problem}") from None
    return v


def _seed(v: Any) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or v < 0:
        if isinstance(v, float) and v.is_integer() and v >= 0:
            return int(v)
        raise ValueError(f"must be an integer >= 0, got {v!r}")
    return v


def _flag(v: Any) -> bool:
    if not isinstance(v, bool):
        raise ValueError(f"must be true or false, got {v!r}")
    return v


def _mismatch_text(v: Any) -> str | None:
    """A ``--mismatch`` text, normalised (``nominal`` for none; None: the preset's)."""
    if v is None:
        return None
    if not isinstance(v, str) or not v:
        raise ValueError(f"must be nominal or key=value,... as --mismatch, got {v!r}")
    if v == "nominal":
        return v
    try:
        return parse_mismatch(v).label()
    except ConfigError as exc:
        raise ValueError(f"({v!r}): {str(exc).removeprefix('--mismatch ')}") from None


#: factor name -> (check returning the normalised value, default)
FACTORS: Mapping[str, tuple[Callable[[Any], Any], Any]] = {
    "controller": (_controller, "smc_rbf"),
    "preset": (checks.text, "bench"),
    "scenario": (checks.choice(scenarios.names), scenarios.DEFAULT),
    **{f.factor: (f.check, f.default) for f in SCENARIO_FIELDS},
    "seed": (_seed, 0),
    "rate_hz": (checks.number(0.0, True, none=True), None),
    "duration_s": (checks.number(0.0, True, none=True), None),
    "quantize_wire": (_flag, False),
    "gyro_noise_scale": (checks.number(0.0, False), 1.0),
    "mismatch": (_mismatch_text, None),
    **{f"mismatch.{k}": (checks.number(0.0, True), 1.0) for k in MISMATCH_KEYS},
    "plant_fmu": (checks.text, None),
    "plant_map": (checks.text, None),
}
#: factors left out of a case's key while unset (added after keys were in use: --resume)
_KEY_IF_SET = ("plant_fmu", "plant_map")


def check_factor(name: str, value: Any) -> Any:
    """``value`` normalised for factor ``name``; ``ValueError("must be ..., got ...")``."""
    return FACTORS[name][0](value)


@lru_cache(maxsize=64)
def load_case_preset(name: str, rate_hz: float | None = None) -> Preset:
    """The preset ``name`` (cached per process), at ``rate_hz`` when given."""
    preset = load_preset(name)
    if rate_hz is not None and rate_hz != preset.rate_hz:
        preset = dataclasses.replace(preset, rate_hz=float(rate_hz))
    return preset


@lru_cache(maxsize=64)
def _digest(path: str) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()[:16]


@lru_cache(maxsize=64)
def _default_duration(scenario: str, options: tuple[tuple[str, Any], ...],
                      rate_hz: float) -> float:
    """The scenario's own run length (hil.config.scenarios.build decides it)."""
    spec = scenarios.ScenarioSpec(scenario, **_spec_options(options))
    return scenarios.build(spec, 1.0 / rate_hz).duration_s


@dataclass(frozen=True)
class Case:
    """Every factor of one closed-loop run (see the module docstring), resolved.

    ``index`` is the case's place in its spec's list (results are sorted by it); it is not
    part of the key.
    """

    index: int
    controller: str
    preset: str
    scenario: str
    seed: int
    rate_hz: float
    duration_s: float
    quantize_wire: bool
    gyro_noise_scale: float
    #: (factor, value) of every scenario field that is a factor (:data:`SCENARIO_FIELDS`)
    scenario_factors: tuple[tuple[str, Any], ...] = ()
    mismatch_text: str | None = None  # the ``mismatch`` factor
    scales: tuple[float, ...] = (1.0,) * len(MISMATCH_KEYS)  # the ``mismatch.<key>`` ones
    files_digest: str = ""  # of the preset (and replay, FMU) files: part of the key
    plant_fmu: str | None = None
    plant_map: str | None = None

    def factors(self) -> dict[str, Any]:
        """Factor name -> value (the result columns), in :data:`FACTORS` order."""
        out = dict(self.scenario_factors)
        out.update({k: getattr(self, k) for k in FACTORS
                    if not k.startswith("mismatch") and k not in out})
        out["mismatch"] = self.mismatch_text
        out.update({f"mismatch.{k}": v for k, v in zip(MISMATCH_KEYS, self.scales,
                                                         strict=True)})
        return {k: out[k] for k in FACTORS}

    @property
    def mismatch(self) -> Mismatch:
        """The plant's mismatch of this case (module docstring: the text, or the preset's
        own section, times the ``mismatch.<key>`` factors)."""
        if self.mismatch_text is None:
            base = self.run_preset().mismatch
        else:
            base = parse_mismatch(None if self.mismatch_text == "nominal"
                                  else self.mismatch_text)
        if all(v == 1.0 for v in self.scales):
            return base
        return Mismatch(**{k: getattr(base, k) * v
                           for k, v in zip(MISMATCH_KEYS, self.scales, strict=True)})

    @property
    def key(self) -> str:
        """A hash of every factor and of the files read: equal keys, equal results."""
        factors = {k: v for k, v in self.factors().items()
                   if v is not None or k not in _KEY_IF_SET}
        text = json.dumps([factors, self.files_digest], sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    @property
    def ticks(self) -> int:
        return int(round(self.duration_s * self.rate_hz))

    def label(self) -> str:
        """A short readable name (for tables and figures)."""
        parts = [self.controller, self.preset, self.scenario_spec().label, f"seed {self.seed}"]
        if self.mismatch_text is not None or any(v != 1.0 for v in self.scales):
            parts.append(self.mismatch.label())
        if self.gyro_noise_scale != 1.0:
            parts.append(f"noise x{self.gyro_noise_scale:g}")
        if self.quantize_wire:
            parts.append("wire")
        return ", ".join(parts)

    # ------------------------------------------------------------- the pieces of its run
    def run_preset(self) -> Preset:
        return load_case_preset(self.preset, self.rate_hz)

    def factor(self, name: str) -> Any:
        """The value of scenario factor ``name`` (``road_class``, ``excitation``)."""
        return dict(self.scenario_factors)[name]

    def scenario_spec(self) -> scenarios.ScenarioSpec:
        return scenarios.ScenarioSpec(self.scenario, duration_s=self.duration_s,
                                      seed=self.seed, **_spec_options(self.scenario_factors))

    def batch_key(self) -> tuple[Any, ...]:
        """The scenario factors the runs of one batch must share (all but the per-case
        ones: hil/config/scenarios/base.py Field.per_case)."""
        return tuple(kv for kv, f in zip(self.scenario_factors, SCENARIO_FIELDS, strict=True)
                     if not f.per_case)

    def per_case_key(self) -> tuple[Any, ...]:
        """The per-case scenario factors (a road's class and speed), to order a batch."""
        return tuple(v for (_, v), f in zip(self.scenario_factors, SCENARIO_FIELDS,
                                             strict=True) if f.per_case)

    def plant_params(self) -> PlantParams:
        """The simulated plant: the preset's with the mismatch and the noise scale (as
        hil.run.factory.make_plant, then the noise)."""
        base = self.run_preset().plant
        return sensor_scaled_params(apply_mismatch(base, self.mismatch),
                                    self.gyro_noise_scale)


def case_from_factors(index: int, values: Mapping[str, Any]) -> Case:
    """A resolved :class:`Case` from factor values (missing ones take their defaults).

    Raises ``ValueError`` (message ``<factor> must be ...``) or the ConfigError of a preset
    or excitation file that cannot be read.
    """
    v: dict[str, Any] = {k: d for k, (_, d) in FACTORS.items()}
    for k, x in values.items():
        try:
            v[k] = check_factor(k, x)
        except ValueError as exc:
            raise ValueError(f"{k} {exc}") from None
    preset = load_case_preset(v["preset"])
    rate = v["rate_hz"] if v["rate_hz"] is not None else preset.rate_hz
    files = [str(preset.path), *scenarios.kind(v["scenario"]).factor_files(v)]
    check_fmu_factors(v, 1.0 / rate)
    files += [v[k] for k in _KEY_IF_SET if v[k] is not None]
    factors = tuple((f.factor, v.pop(f.factor)) for f in SCENARIO_FIELDS)
    duration = v["duration_s"]
    if duration is None:
        duration = _default_duration(v["scenario"], factors, rate)
    text = v.pop("mismatch")
    scales = tuple(float(v.pop(f"mismatch.{k}")) for k in MISMATCH_KEYS)
    try:
        digest = "/".join(_digest(f) for f in files)
    except OSError as exc:
        raise ValueError(f"excitation cannot be read: {exc.strerror or exc}") from None
    case = Case(index=index, mismatch_text=text, scales=scales, files_digest=digest,
                scenario_factors=factors,
                **{**v, "rate_hz": float(rate), "duration_s": float(duration)})
    try:  # a mismatch that makes an invalid or implausible plant fails here, not later
        check_plant(case.plant_params(), preset.allow_implausible)
    except ConfigError as exc:
        raise ValueError(str(exc).removeprefix("--")) from None
    return case


def _spec_options(factors: tuple[tuple[str, Any], ...]) -> dict[str, Any]:
    """Scenario factors (factor -> value) as ScenarioSpec options (field -> value)."""
    return {f.name: v for f, (_, v) in zip(SCENARIO_FIELDS, factors, strict=True)}


def sensor_scaled_params(base: PlantParams, gyro_noise_scale: float) -> PlantParams:
    """``base`` with both gyros' noise standard deviations times ``gyro_noise_scale``."""
    if gyro_noise_scale == 1.0:
        return base
    r = dataclasses.replace
    s = base.sensors
    return r(base, sensors=r(
        s, az=r(s.az, gyro_noise_std_rad_s=s.az.gyro_noise_std_rad_s * gyro_noise_scale),
        el=r(s.el, gyro_noise_std_rad_s=s.el.gyro_noise_std_rad_s * gyro_noise_scale)))
