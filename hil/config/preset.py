"""Typed presets from YAML, validated once at start-up.

A preset names a plant (a base from :mod:`plant.params` plus overrides: the truth the
controllers face), separately the controllers' nominal model (``model:``, hil/config/model.py:
by default derived from the nominal plant ``plant_base``, never from the overrides), an
optional plant/model ``mismatch:`` (hil/config/mismatch.py; ``--mismatch`` replaces it), the
gains of each software controller and the bridge's safety settings. Every error names the file, the
dotted key and what was expected, e.g.::

    configs/presets/bench.yaml: bridge.watchdog_ms must be > 0, got -3

The plant (as given, and as it runs with its mismatch) must lie in plant/plausible.py's
ranges (docs/plant.md, "Plausible ranges") unless ``allow_implausible: true`` in the preset
or ``load_preset(..., allow_implausible=True)`` (``--allow-implausible``); what is allowed
is kept in ``Preset.implausible`` for the console to say. ``rate_hz`` is in [1, 20000] Hz,
as ``--rate-hz``.

Files are looked up by name in ``configs/`` (``HIL_CONFIG_DIR`` overrides it) or taken as a
path when the argument contains a ``/`` or ends in ``.yaml``.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

from hil.config.files import check_keys, load_yaml, resolve
from hil.config.mismatch import (
    NOMINAL,
    Mismatch,
    apply_mismatch,
    mismatch_from_dict,
    parse_mismatch,
)
from hil.config.model import model_from_section
from hil.config.plausibility import check_plant
from hil.controllers import registry as controller_registry
from hil.controllers.model import DspModel
from hil.errors import ConfigError
from paramspec import Spec, check, choice, flag, param, validate
from plant.params import PlantParams


@dataclass(frozen=True)
class BridgeSettings:
    """Safety and timing settings of the plant side of the bridge, each one paramspec
    declaration (its check, its row in docs/parameters.md)."""

    watchdog_ms: float = param(5.0, low=0.0, low_strict=True, unit="ms",
                               doc="no valid command for this long puts the plant in safe "
                                   "state")
    max_bad_frames_in_row: int = param(10, kind="integer", low=1,
                                       doc="this many rejected frames in a row trip the "
                                           "watchdog")
    lockstep_timeout_ms: float = param(2000.0, low=0.0, low_strict=True, unit="ms",
                                       doc="in lock-step mode, waiting longer than this for "
                                           "the command answering the current tick is a "
                                           "fault")
    status_period_ms: float = param(50.0, low=0.0, low_strict=True, unit="ms",
                                    doc="period of the status/heartbeat frames (protocol "
                                        "cycle time)")
    max_delta_counter: int = param(3, kind="integer", low=1, high=14,
                                   doc="largest alive-counter jump accepted on the commands "
                                       "(E2E Profile 2's MaxDeltaCounter: 3 accepts two "
                                       "lost frames in between)")

    def __post_init__(self) -> None:
        validate(self, "bridge")

    # the YAML keys are in milliseconds (what a bench engineer writes); the loop works in
    # seconds, converted here and nowhere else
    @property
    def watchdog_s(self) -> float:
        return self.watchdog_ms / 1e3

    @property
    def lockstep_timeout_s(self) -> float:
        return self.lockstep_timeout_ms / 1e3

    @property
    def status_period_s(self) -> float:
        return self.status_period_ms / 1e3


@dataclass(frozen=True)
class Preset:
    """A validated preset: the plant parameters, controller gains and bridge settings.

    ``plant`` is the preset's plant before the ``mismatch`` factors (hil.run.factory's
    ``make_plant`` applies them); ``model`` is what the controllers know of it.
    """

    name: str
    path: Path
    description: str
    plant: PlantParams
    model: DspModel
    controllers: dict[str, dict[str, Any]] = field(default_factory=dict)
    bridge: BridgeSettings = field(default_factory=BridgeSettings)
    rate_hz: float = 1000.0
    mismatch: Mismatch = NOMINAL
    allow_implausible: bool = False
    implausible: tuple[str, ...] = ()  # what was allowed (hil/config/plausibility.py)

    @property
    def dt_s(self) -> float:
        return 1.0 / self.rate_hz


#: what the messages of an empty preset say it needs
NEEDS = (f"a preset needs controllers: with the gains of each controller it runs, one or more "
         f"of {', '.join(controller_registry.NAMES)}; configs/presets/bench.yaml is one")
PRESET_KEYS = {"preset", "description", "plant_base", "plant", "model", "mismatch", "controllers",
               "bridge", "rate_hz", "allow_implausible"}
RATE_HZ_RANGE = (1.0, 20_000.0)  # the loop's rate, a preset's rate_hz as --rate-hz


def load_preset(name_or_path: str, allow_implausible: bool = False) -> Preset:
    """Load and validate a preset (``bench``, ``paper-literal`` or a path).

    A plant outside plant/plausible.py's ranges is refused unless ``allow_implausible``
    (``--allow-implausible``) or the preset's own ``allow_implausible: true``.
    """
    from plant import params as plant_params

    path = resolve("presets", name_or_path)
    data = load_yaml(path, empty=f"the preset is empty ({NEEDS})")
    if not data:
        raise ConfigError(f"{path}: the preset is empty ({NEEDS})")
    check_keys(data, PRESET_KEYS, "", path)

    bases = {"bench": plant_params.BENCH, "paper": plant_params.PAPER}
    try:  # the preset's top-level keys in paramspec's one form, as every other parameter
        base_name = choice("plant_base", data.get("plant_base", "bench"), tuple(bases))
        allow = flag("allow_implausible", data.get("allow_implausible", False))
        lo, hi = RATE_HZ_RANGE
        rate_hz = check(Spec(low=lo, high=hi, unit="Hz"), "rate_hz", data.get("rate_hz", 1000.0))
    except ValueError as exc:
        raise ConfigError(f"{path}: {exc}") from None
    plant_over = data.get("plant") or {}
    if not isinstance(plant_over, dict):
        raise ConfigError(f"{path}: plant must be a mapping, got {type(plant_over).__name__}")
    try:
        plant = plant_params.params_from_dict(plant_over, base=bases[base_name])
    except (ValueError, TypeError, KeyError) as exc:
        raise ConfigError(f"{path}: plant.{_strip_quotes(exc)}") from None
    allow = allow or allow_implausible
    try:
        check_plant(plant, allow)
    except ValueError as exc:
        raise ConfigError(f"{path}: {exc}") from None
    model = model_from_section(data.get("model"), base_name, path)
    mismatch = mismatch_from_dict(data.get("mismatch"), path)
    try:
        implausible = _check_mismatched(plant, mismatch, allow, "mismatch:")  # at load
    except ConfigError as exc:
        raise ConfigError(f"{path}: {str(exc).removeprefix('--')}") from None

    controllers = data.get("controllers") or {}
    if not isinstance(controllers, dict):
        raise ConfigError(f"{path}: controllers must be a mapping of controller: gains")
    for name, gains in controllers.items():
        # a built-in, an entry point or module:Class (hil/controllers/registry.py)
        try:
            controller_registry.resolve(name)
        except ValueError as exc:
            raise ConfigError(f"{path}: controllers.{exc}") from None
        if not isinstance(gains, dict):
            raise ConfigError(f"{path}: controllers.{name} must be a mapping of gains")
        _validate_gains(name, gains, path)

    bridge_data = data.get("bridge") or {}
    if not isinstance(bridge_data, dict):
        raise ConfigError(f"{path}: bridge must be a mapping")
    check_keys(bridge_data, {f.name for f in fields(BridgeSettings)}, "bridge", path)
    try:
        bridge = BridgeSettings(**bridge_data)
    except ValueError as exc:
        raise ConfigError(f"{path}: {exc}") from None

    if not controllers:  # last: an error in what is given says more than what is not
        state = "is missing" if data.get("controllers") is None else "is empty"
        raise ConfigError(f"{path}: controllers: {state} ({NEEDS})")

    return Preset(
        name=str(data.get("preset", path.stem)),
        path=path,
        description=str(data.get("description", "")),
        plant=plant,
        model=model,
        mismatch=mismatch,
        controllers={k: dict(v) for k, v in controllers.items()},
        bridge=bridge,
        rate_hz=float(rate_hz),
        allow_implausible=allow,
        implausible=implausible,
    )


def with_mismatch(preset: Preset, spec: str | None) -> Preset:
    """``preset`` with ``--mismatch SPEC`` in place of its ``mismatch:`` section (None: as
    it is). Validated here, against the preset's plant: one line and exit code 2."""
    if spec is None:
        return preset
    mismatch = parse_mismatch(spec)
    implausible = _check_mismatched(preset.plant, mismatch, preset.allow_implausible,
                                    "--mismatch")
    return dataclasses.replace(preset, mismatch=mismatch, implausible=implausible)


def _check_mismatched(plant: PlantParams, mismatch: Mismatch, allow: bool,
                      source: str) -> tuple[str, ...]:
    """The plant as it runs (``mismatch`` applied) valid and plausible; ConfigError if not,
    else what was allowed (hil/config/plausibility.py). ``source``: where the mismatch
    came from, for the message."""
    truth = apply_mismatch(plant, mismatch)
    context = "" if mismatch.nominal else f"with {source} {mismatch.label()}, "
    try:
        return check_plant(truth, allow, context)
    except ValueError as exc:
        raise ConfigError(str(exc)) from None


def _validate_gains(name: str, gains: dict[str, Any], path: Path) -> None:
    """Build the gain dataclass once so a bad gain fails at load, not mid-run."""
    try:
        controller_registry.gains_from_dict(name, gains)
    except (ValueError, TypeError) as exc:
        raise ConfigError(f"{path}: {_strip_quotes(exc)}") from None


def _strip_quotes(exc: BaseException) -> str:
    text = str(exc)
    if len(text) >= 2 and text[0] == text[-1] == "'":
        text = text[1:-1]
    return text
