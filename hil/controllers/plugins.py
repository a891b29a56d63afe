"""Controllers from outside the package: ``module:Class`` and the entry-point group.

python-can's ``can.interface`` entry points are the pattern: a package declares
``name = "module:Class"`` under the group :data:`GROUP` in its pyproject, and the name
becomes a controller like the built-ins; without packaging, ``module:Class`` names the
class directly (the module importable on ``PYTHONPATH``). docs/controllers.md says how to
write one.

What the class must provide (each missing thing is one line, :class:`ControllerLookupError`):

* a concrete subclass of :class:`hil.controllers.Controller` (``reset`` and ``_compute``);
* a constructor ``Class(gains, reference, model, dt_s)``, as the built-ins' (gains: an
  instance of ``gains_type`` or None; reference: the scenario's
  :class:`~hil.controllers.Reference`; model: the DSP's
  :class:`~hil.controllers.NominalModel`; dt_s: the loop period, s);
* ``gains_type``: a :class:`hil.controllers.gains.Gains` dataclass whose defaults are valid,
  or None (the default: the controller takes no gains);
* optionally ``label`` (a non-empty str, default the class name),
  ``needs_mass_matrix`` (bool, default False) and ``tune_space`` (tools/tune.py's search
  space: (gain, axis 0 / 1 or None, log10 low, log10 high) per searched gain).

Standard library only besides the package's own base classes (a pure layer).
"""

from __future__ import annotations

import importlib
import inspect
import math
from dataclasses import dataclass
from functools import lru_cache
from importlib import metadata
from typing import Any

from .base import Controller
from .gains import Gains

__all__ = ["GROUP", "ControllerLookupError", "PluginClass", "TuneDim", "clear_entry_points",
           "entry_point_names", "entry_point_target", "gains_error", "load_class"]

#: the entry-point group a package registers its controllers under
GROUP = "stabilizer_hil.controllers"


#: one searched gain of tools/tune.py: (gain, axis 0 / 1 or None for a scalar, log10 bounds)
TuneDim = tuple[str, int | None, float, float]


class ControllerLookupError(ValueError):
    """A controller name that does not resolve; ``str()`` is ``"<name>: <problem>"``."""

    def __init__(self, name: str, problem: str) -> None:
        super().__init__(f"{name}: {problem}")
        self.name = name
        self.problem = problem


@dataclass(frozen=True)
class PluginClass:
    """An external controller class, checked: what a registry row needs of it."""

    cls: type[Controller]
    label: str
    gains: type[Gains] | None
    needs_mass_matrix: bool
    source: str  # "module:Class", and the entry point's distribution when it came from one
    tune_space: tuple[TuneDim, ...] = ()  # tools/tune.py's search space, if it declares one


@lru_cache(maxsize=1)
def _entry_points() -> dict[str, str]:
    """Entry-point name -> "module:Class" of the group (the first one of a name wins)."""
    out: dict[str, str] = {}
    for ep in metadata.entry_points(group=GROUP):
        out.setdefault(ep.name, ep.value)
    return out


def clear_entry_points() -> None:
    """Read the group again on the next lookup (a package installed meanwhile)."""
    _entry_points.cache_clear()


def entry_point_names() -> tuple[str, ...]:
    """The names installed under :data:`GROUP`, sorted."""
    return tuple(sorted(_entry_points()))


def entry_point_target(name: str) -> str | None:
    """The ``module:Class`` an entry point of :data:`GROUP` names, or None."""
    return _entry_points().get(name)


def _import(name: str, module: str) -> Any:
    try:
        return importlib.import_module(module)
    except ModuleNotFoundError as exc:
        if exc.name is not None and (module == exc.name or module.startswith(exc.name + ".")):
            raise ControllerLookupError(
                name, f"no module named {exc.name!r} (is its directory on PYTHONPATH?)"
            ) from None
        raise ControllerLookupError(name, f"importing {module} failed: {exc}") from None
    except Exception as exc:  # the user's module raised while importing: one line
        raise ControllerLookupError(
            name, f"importing {module} failed: {type(exc).__name__}: {exc}") from None


def load_class(name: str, target: str, source: str) -> PluginClass:
    """The checked class ``target`` ("module:Class", Class may be dotted) for ``name``."""
    module, sep, attr = target.partition(":")
    if not sep or not module or not attr or ":" in attr:
        raise ControllerLookupError(name, f"{target!r} is not module:Class")
    obj: Any = _import(name, module)
    for part in attr.split("."):
        if not hasattr(obj, part):
            raise ControllerLookupError(name, f"module {module} has no {attr!r}")
        obj = getattr(obj, part)
    return _check_class(name, obj, source)


def gains_error(name: str, gains: type[Gains], exc: BaseException) -> str:
    """An outside gains type's error, its keys named ``controllers.<name>.<key>`` like the
    built-ins' (where the type kept the default ``KEY``)."""
    text = str(exc)
    if gains.KEY == Gains.KEY:
        text = text.replace(f"{Gains.KEY}.", f"controllers.{name}.", 1)
    return text


def _check_class(name: str, cls: Any, source: str) -> PluginClass:
    if not (isinstance(cls, type) and issubclass(cls, Controller)):
        raise ControllerLookupError(
            name, f"{getattr(cls, '__name__', cls)!r} is not a subclass of "
                  f"hil.controllers.Controller (got {type(cls).__name__})")
    missing = sorted(getattr(cls, "__abstractmethods__", ()))
    if missing:
        raise ControllerLookupError(
            name, f"{cls.__name__} does not implement {', '.join(missing)} (a Controller "
                  "writes reset() and _compute(t_s, meas))")
    try:
        inspect.signature(cls).bind(None, None, None, 1e-3)
    except TypeError:
        raise ControllerLookupError(
            name, f"{cls.__name__}{inspect.signature(cls)} must take (gains, reference, "
                  "model, dt_s)") from None
    except ValueError:  # no signature to read (a C extension): let the call tell
        pass
    gains = getattr(cls, "gains_type", None)
    if gains is not None:
        if not (isinstance(gains, type) and issubclass(gains, Gains)):
            raise ControllerLookupError(
                name, f"{cls.__name__}.gains_type must be a hil.controllers.Gains subclass "
                      f"or None, got {gains!r}")
        try:
            gains.from_dict(None)
        except (ValueError, TypeError) as exc:
            raise ControllerLookupError(
                name, f"{cls.__name__}.gains_type's defaults are not valid gains: "
                      f"{gains_error(name, gains, exc)}") from None
    label = getattr(cls, "label", cls.__name__)
    if not isinstance(label, str) or not label.strip():
        raise ControllerLookupError(name, f"{cls.__name__}.label must be a non-empty str, "
                                          f"got {label!r}")
    needs = getattr(cls, "needs_mass_matrix", False)
    if not isinstance(needs, bool):
        raise ControllerLookupError(name, f"{cls.__name__}.needs_mass_matrix must be true "
                                          f"or false, got {needs!r}")
    return PluginClass(cls, label, gains, needs, source, _tune_space(name, cls, gains))


def _tune_space(name: str, cls: type, gains: type[Gains] | None) -> tuple[TuneDim, ...]:
    """The optional ``tune_space`` of an outside class, checked (empty: not declared)."""
    space = getattr(cls, "tune_space", None)
    if space is None:
        return ()
    fields = set() if gains is None else set(getattr(gains, "__dataclass_fields__", {}))
    items = space if isinstance(space, (list, tuple)) else [space]
    out = []
    for i, item in enumerate(items):
        ok = (isinstance(item, (list, tuple)) and len(item) == 4
              and isinstance(item[0], str) and item[0] in fields
              and (item[1] is None or type(item[1]) is int and item[1] in (0, 1))
              and all(isinstance(v, (int, float)) and not isinstance(v, bool)
                      and math.isfinite(v) for v in item[2:]) and item[2] < item[3])
        if not ok:
            raise ControllerLookupError(
                name, f"{cls.__name__}.tune_space[{i}] must be (a gain of its gains_type, "
                      f"axis 0 / 1 or None, log10 low < log10 high), got {item!r}")
        out.append((str(item[0]), item[1], float(item[2]), float(item[3])))
    if not out:
        raise ControllerLookupError(name, f"{cls.__name__}.tune_space is empty")
    return tuple(out)
