"""What every scenario is made of: its fields, its spec, the runnable Scenario, the base
class one scenario module subclasses, and the registry (:data:`REGISTRY`, :func:`register`;
hil/config/scenarios/__init__.py registers the built-in ones). The registry lives here, with
the spec that looks names up in it, so that the package has no import cycle.

A scenario kind (:class:`ScenarioKind`) holds everything the rest of the code needs to
know of one scenario: its name, its fields (type, default, checks, CLI flag, sweep
factor), its label, its scalar build (reference, hull motion, duration, metric window) and
its batched excitation for the sweep (one hull motion per case). Nothing outside this
package branches on a scenario's name.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, ClassVar

from hil.controllers import Reference
from hil.errors import ConfigError
from plant.batch import HullMotionBatch
from plant.excitation import HullMotion


def _same(v: Any) -> Any:
    return v


@dataclass(frozen=True)
class Field:
    """One option of a scenario.

    Attributes
    ----------
    name : the :class:`ScenarioSpec` attribute (``road_class``, ``excitation_path``).
    default : its value when not given (on the command line, in a sweep, in code).
    flag : its command-line flag (``--road-class``); ``cli`` the rest of its argparse
        keywords (``type``, ``metavar``, ``action``); ``help`` its help text. The flag's
        argparse default is None (or False for a switch) so that a given flag is known.
    from_cli : the flag's value as the spec takes it (``str.upper`` for a road class).
    factor : its sweep factor (also its result column), or None when a sweep cannot vary it.
        The sweep takes the factors of the scenarios registered when
        hil.campaign.sweep.cases is first imported (the package's own, registered at its
        import); a scenario registered later runs in a sweep with its fields' defaults.
    check : the sweep factor's check: the normalised value, or ``ValueError("must be ...")``.
    kind : its value's type in a results table: "str", "float", "int" or "bool".
    per_case : whether the runs of one batch may differ in it (the road's class and speed:
        :meth:`ScenarioKind.batched_hull` gives each its own hull); otherwise it is part
        of the batch's group key.
    """

    name: str
    default: Any
    flag: str
    help: str
    cli: Mapping[str, Any] = field(default_factory=dict)
    from_cli: Callable[[Any], Any] = _same
    factor: str | None = None
    check: Callable[[Any], Any] = _same
    kind: str = "float"
    per_case: bool = False

    @property
    def dest(self) -> str:
        """The argparse attribute of :attr:`flag`."""
        return self.flag.lstrip("-").replace("-", "_")


class ScenarioSpec:
    """A scenario as asked for (the command line, a sweep case, code), validated.

    ``ScenarioSpec(name, duration_s=None, seed=0, **options)``: ``options`` are the
    fields of scenario ``name`` (missing ones take their defaults, read as attributes:
    ``spec.road_class``). Fields of another registered scenario are accepted and dropped
    (a sweep case carries every scenario's factors); any other name is refused.
    :func:`hil.config.scenarios.build` turns it into a :class:`Scenario`.
    """

    __slots__ = ("name", "duration_s", "seed", "_options")

    def __init__(self, name: str = "step", *, duration_s: float | None = None, seed: int = 0,
                 **options: Any) -> None:
        k = kind(name)
        own = {f.name: f for f in k.fields}
        others = {f.name for other in REGISTRY.values() for f in other.fields}
        unknown = sorted(set(options) - set(own) - others)
        if unknown:
            raise TypeError(f"ScenarioSpec: no scenario takes {', '.join(unknown)}")
        values = {n: options.get(n, f.default) for n, f in own.items()}
        for attr, value in (("name", name), ("duration_s", duration_s), ("seed", seed),
                            ("_options", values)):
            object.__setattr__(self, attr, value)
        if duration_s is not None and not duration_s > 0:
            raise ConfigError(f"--duration-s must be > 0, got {duration_s}")
        k.check(self)

    def __getattr__(self, name: str) -> Any:
        try:
            return object.__getattribute__(self, "_options")[name]
        except KeyError:
            raise AttributeError(f"scenario {self.name} has no field {name}") from None

    def __setattr__(self, name: str, value: Any) -> None:
        raise AttributeError("ScenarioSpec is frozen")

    def __reduce__(self) -> tuple[Any, ...]:  # pickle, copy: through the checks again
        return (_spec_of, (self.as_dict(),))

    @property
    def options(self) -> dict[str, Any]:
        """The scenario's own fields, name -> value."""
        return dict(self._options)

    def as_dict(self) -> dict[str, Any]:
        """Name, duration, seed and fields: ``ScenarioSpec(**spec.as_dict()) == spec``."""
        return {"name": self.name, "duration_s": self.duration_s, "seed": self.seed,
                **self._options}

    @property
    def label(self) -> str:
        return kind(self.name).label(self)

    def _key(self) -> tuple[Any, ...]:
        return (self.name, self.duration_s, self.seed, tuple(sorted(self._options.items())))

    def __eq__(self, other: object) -> bool:
        return isinstance(other, ScenarioSpec) and self._key() == other._key()

    def __hash__(self) -> int:
        return hash(self._key())

    def __repr__(self) -> str:
        opts = "".join(f", {k}={v!r}" for k, v in self._options.items())
        return (f"ScenarioSpec({self.name!r}, duration_s={self.duration_s!r}, "
                f"seed={self.seed!r}{opts})")


def _spec_of(d: dict[str, Any]) -> ScenarioSpec:
    return ScenarioSpec(**d)


@dataclass(frozen=True)
class Scenario:
    """A runnable scenario.

    Attributes
    ----------
    reference : the inertial reference (``sample(t_s)``, ``reference(t_s)``), rad.
    excitation : the hull motion, or None (static hull).
    window_s : (start, end) of Eq. 17's mean-absolute-error window.
    step_time_s, step_rad : the step command (settling and overshoot refer to it), or None.
    """

    spec: ScenarioSpec
    duration_s: float
    reference: Reference
    excitation: HullMotion | None
    window_s: tuple[float, float]
    step_time_s: float | None
    step_rad: tuple[float, float] | None
    notes: tuple[str, ...] = ()  # what was done to the excitation (replay), one line each
    excitation_source: dict[str, Any] | None = None  # the replayed file (summary.json)


def window(duration_s: float) -> tuple[float, float]:
    """Eq. 17's 6-10 s window, shrunk to the last 40 % for runs shorter than 10 s."""
    if duration_s >= 10.0:
        return (6.0, 10.0)
    return (0.6 * duration_s, duration_s)


class ScenarioKind:
    """One scenario: subclass, set the class attributes, implement :meth:`build`, and
    register an instance (hil/config/scenarios/__init__.py, or :func:`register`)."""

    name: ClassVar[str]
    help: ClassVar[str]  # one clause of ``--scenario``'s help
    fields: ClassVar[tuple[Field, ...]] = ()
    #: whether :meth:`batched_hull` makes each run its own hull (the sweep's dry run times
    #: making them apart from the loop)
    per_case_hull: ClassVar[bool] = False
    #: whether its reference is a step command (settling time and overshoot measure it)
    commands_step: ClassVar[bool] = False

    def check(self, spec: ScenarioSpec) -> None:
        """Refuse a spec whose fields are wrong (ConfigError naming the flag)."""

    def label(self, spec: ScenarioSpec) -> str:
        """A short readable name (run directories, tables)."""
        return self.name

    def build(self, spec: ScenarioSpec, dt_s: float) -> Scenario:
        """The reference and the hull excitation of ``spec`` at the plant rate."""
        raise NotImplementedError

    def batched_hull(self, specs: Sequence[ScenarioSpec], dt_s: float,
                     duration_s: float) -> HullMotionBatch | None:
        """One hull motion per run of a batch, stacked; None (the default) when every run
        shares the built scenario's own excitation (a still hull, a replayed file)."""
        return None

    def factor_files(self, values: Mapping[str, Any]) -> tuple[str, ...]:
        """The files a sweep case of factor ``values`` reads (their digest is part of its
        key); ``ValueError("<factor> must be ...")`` when a needed factor is missing."""
        return ()

    def hull_samples(self, spec: ScenarioSpec, dt_s: float) -> int | None:
        """How many hull samples :meth:`build` would synthesise, when it synthesises a
        hull (checked against a table's limit before a long one is made); None otherwise."""
        return None

    def constants(self, spec: ScenarioSpec) -> list[tuple[str, Any, str | None, str]]:
        """(name, value, unit, description) of what was tabled at an FMU export."""
        return []


# ------------------------------------------------------------------ the registry
#: name -> scenario, in registration order (the order of ``--scenario``'s choices)
REGISTRY: dict[str, ScenarioKind] = {}
DEFAULT = "step"  # ``--scenario``'s and a sweep's default


def register(k: ScenarioKind) -> ScenarioKind:
    """Add scenario ``k`` (refused when its name is taken, or a field name or flag clashes
    with another scenario's field of a different meaning)."""
    if k.name in REGISTRY:
        raise ValueError(f"scenario {k.name!r} is registered already")
    for f in k.fields:
        for other in fields():
            if (f.name == other.name) != (f.flag == other.flag) or (
                    f.factor is not None and f.factor == other.factor and f.name != other.name):
                raise ValueError(f"scenario {k.name!r}: field {f.name} ({f.flag}) clashes "
                                 f"with {other.name} ({other.flag})")
    REGISTRY[k.name] = k
    return k


def unregister(name: str) -> None:
    """Remove scenario ``name`` (tests that register their own)."""
    del REGISTRY[name]


def names() -> tuple[str, ...]:
    return tuple(REGISTRY)


def kind(name: str) -> ScenarioKind:
    """The scenario ``name``; ConfigError naming the choices otherwise."""
    try:
        return REGISTRY[name]
    except (KeyError, TypeError):
        raise ConfigError(f"--scenario must be one of {', '.join(REGISTRY)}, "
                          f"got {name!r}") from None


def commands_step(name: str) -> bool:
    """Whether scenario ``name`` commands a step (False for a name not registered, as in
    an older campaign's results)."""
    k = REGISTRY.get(name)
    return k is not None and k.commands_step


def fields() -> tuple[Field, ...]:
    """Every registered scenario's fields, each name once, in registration order."""
    seen: dict[str, Field] = {}
    for k in REGISTRY.values():
        for f in k.fields:
            seen.setdefault(f.name, f)
    return tuple(seen.values())
