"""The one list of software controllers: name -> gains type and constructor.

Every other place that needs the names (presets, the command line, the tuner, the
reproduction) reads them from here; adding a controller is one entry.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

from .base import Controller, NominalModel, Reference
from .gains import Gains, PaperSmcRbfGains, PidGains, SmcGains, SmcRbfGains
from .pid import PidController
from .smc import PlainSmcController
from .smc_rbf import SmcRbfController
from .smc_rbf_paper import PaperSmcRbfController


@dataclass(frozen=True)
class ControllerEntry:
    """How to build one controller.

    ``needs_mass_matrix``: the controller uses the nominal model's M(q) (the SMCs do).
    """

    name: str
    label: str
    gains: type[Gains]
    build: Callable[[Any, Reference | object, Any, float], Controller]
    needs_mass_matrix: bool


REGISTRY: Mapping[str, ControllerEntry] = MappingProxyType({
    # the paper's Eqs. 9-15 as printed (typos fixed as documented): the reproduction's
    "smc_rbf_paper": ControllerEntry("smc_rbf_paper", "SMC-RBF (paper)", PaperSmcRbfGains,
                                     PaperSmcRbfController, True),
    # the network redesigned for the disturbances the plant has (hil/controllers/smc_rbf.py)
    "smc_rbf": ControllerEntry("smc_rbf", "SMC-RBF", SmcRbfGains, SmcRbfController, True),
    # plain SMC: the ablation of either network (on the bench: smc_rbf's gains, network off)
    "smc": ControllerEntry("smc", "SMC", SmcGains, PlainSmcController, True),
    "pid": ControllerEntry("pid", "PID", PidGains, PidController, False),
})

#: the controller names, in the order tables and figures show them
NAMES: tuple[str, ...] = tuple(REGISTRY)


def entry(name: str) -> ControllerEntry:
    """The registry entry of ``name``; ``ValueError`` naming the known ones otherwise."""
    try:
        return REGISTRY[name]
    except KeyError:
        raise ValueError(f"controllers.name must be one of {', '.join(NAMES)}, "
                         f"got {name!r}") from None


def gains_from_dict(name: str, d: Mapping[str, Any] | None) -> Gains:
    """Validated gains for controller ``name`` from a mapping (missing keys: defaults)."""
    return entry(name).gains.from_dict(d)


__all__ = ["REGISTRY", "NAMES", "ControllerEntry", "entry", "gains_from_dict", "NominalModel"]
