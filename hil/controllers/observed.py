"""``<controller>+eso``: any controller with the disturbance observer's compensation on.

The name ``pid+eso`` (``smc_rbf+eso``, ``mypd:PdController+eso``, ...) resolves in
hil/controllers/registry.py to a row built here from the row of ``pid``:

* its gains type is ``pid``'s with the option's fields (hil/controllers/eso.py
  :class:`~hil.controllers.eso.EsoOption`: ``eso_omega_o_rad_s``, ``eso_input_lag_s``);
  a preset's ``controllers.pid+eso`` gives them, and without one the preset's
  ``controllers.pid`` is used with the option's defaults (:func:`preset_gains`);
* its controller is ``pid``'s class with a :class:`~hil.controllers.eso.DisturbanceObserver`
  in ``observer``: hil/controllers/base.py ``Controller.update`` then subtracts the
  estimate from the law's torque, inside the limit, and reports the clipped command back;
* ``c_port`` is None and ``batched`` False: the DSP kit's C laws and the sweep engine's
  batched twins have no observer, so ``hil loop --dsp-impl c`` / ``hil dsp --impl c``
  refuse the name in one line (registry.c_port) and ``hil sweep`` runs its cases on the
  scalar loop (hil/engine/controllers/registry.py ``has_batched_twin`` is by name).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from functools import lru_cache
from typing import Any, ClassVar

from .base import Controller, NominalModel, Reference
from .eso import DEFAULT_INPUT_LAG_S, DEFAULT_OMEGA_O_RAD_S, EsoOption, check_option, make_observer
from .gains import Gains

__all__ = ["SUFFIX", "split", "observed_gains", "observed_class", "preset_gains"]

#: the name suffix that switches the observer on
SUFFIX = "+eso"


def split(name: str) -> str | None:
    """The base controller's name of ``name`` if it ends in :data:`SUFFIX`, else None."""
    if isinstance(name, str) and name.endswith(SUFFIX) and len(name) > len(SUFFIX):
        return name[: -len(SUFFIX)]
    return None


@lru_cache(maxsize=64)
def observed_gains(name: str, base: type[Gains] | None) -> type[Gains]:
    """``base`` with the option's fields, its errors named ``controllers.<name>.<key>``."""
    if base is None:
        return dataclasses.make_dataclass(
            "EsoOnlyGains", [], bases=(EsoOption,), frozen=True,
            namespace={"KEY": f"controllers.{name}", "__module__": __name__})

    def __post_init__(self: Any) -> None:
        post = getattr(base, "__post_init__", None)
        if post is not None:
            post(self)
        check_option(self)

    fields = [("eso_omega_o_rad_s", tuple[float, float],
               dataclasses.field(default=DEFAULT_OMEGA_O_RAD_S)),
              ("eso_input_lag_s", float, dataclasses.field(default=DEFAULT_INPUT_LAG_S))]
    ns: dict[str, Any] = {"__post_init__": __post_init__, "__module__": __name__}
    cls = dataclasses.make_dataclass(f"{base.__name__}WithEso", fields, bases=(base,),
                                     frozen=True, namespace=ns)
    cls.KEY = f"controllers.{name}"  # type: ignore[attr-defined]
    return cls


@lru_cache(maxsize=64)
def observed_class(cls: type[Controller]) -> type[Controller]:
    """``cls`` whose :meth:`reset` also resets its observer."""
    def reset(self: Controller) -> None:
        cls.reset(self)
        if self.observer is not None:
            self.observer.reset()

    label: ClassVar[str] = f"{getattr(cls, 'label', cls.__name__)}+ESO"
    return type(f"{cls.__name__}WithEso", (cls,), {"reset": reset, "label": label,
                                                   "__module__": cls.__module__})


def builder(base_build: Any, takes_gains: bool) -> Any:
    """The constructor of the observed row: the base's, then the observer attached."""
    cls = observed_class(base_build) if isinstance(base_build, type) else None

    def build(gains: Any, reference: Reference | object, model: NominalModel,
              dt_s: float) -> Controller:
        if model is None:
            raise ValueError("the observer needs the DSP's model (its mass matrix)")
        ctrl = (cls or base_build)(gains if takes_gains else None, reference, model, dt_s)
        ctrl.observer = make_observer(gains, model, dt_s)
        return ctrl

    return build


def preset_gains(controllers: Mapping[str, Mapping[str, Any]], name: str) -> dict[str, Any]:
    """The preset's gains mapping of ``name``; an observed name that has none takes its
    base controller's (the option's fields then keep their defaults)."""
    if name in controllers:
        return dict(controllers[name])
    base = split(name)
    if base is not None and base in controllers:
        return dict(controllers[base])
    return {}
