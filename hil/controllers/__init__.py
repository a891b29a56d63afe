"""Software controllers that stand in for the bench DSP (numpy only, time passed in)."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from types import MappingProxyType
from typing import Any

from .base import (
    Controller,
    ControllerError,
    GravityFn,
    HoldReference,
    InertialEstimator,
    MassMatrixFn,
    MeasurementLike,
    NominalModel,
    Reference,
    StepReference,
)
from .gains import Gains, PaperSmcRbfGains, PidGains, SmcGains, SmcRbfGains
from .model import DspModel
from .pid import PidController
from .registry import NAMES, REGISTRY, ControllerLookupError, entry, gains_from_dict, resolve
from .smc import PlainSmcController, SlidingModeController
from .smc_rbf import SmcRbfController
from .smc_rbf_paper import PaperSmcRbfController

__all__ = [
    "Controller",
    "ControllerError",
    "ControllerLookupError",
    "MeasurementLike",
    "Reference",
    "StepReference",
    "HoldReference",
    "InertialEstimator",
    "NominalModel",
    "DspModel",
    "Gains",
    "SmcGains",
    "SmcRbfGains",
    "PaperSmcRbfGains",
    "PidGains",
    "SlidingModeController",
    "SmcRbfController",
    "PaperSmcRbfController",
    "PlainSmcController",
    "PidController",
    "PAPER_GAINS",
    "CONTROLLER_NAMES",
    "gains_from_dict",
    "REGISTRY",
    "NAMES",
    "make_controller",
    "resolve",
]

CONTROLLER_NAMES = NAMES  # the registry's (hil/controllers/registry.py)

#: The gains exactly as printed in the paper (Sec. 3.2), with its typos read as documented in
#: smc.py and smc_rbf_paper.py: sgn switching, no β, no weight bounding, no torque limit, no
#: gravity model.
PAPER_GAINS: Mapping[str, PaperSmcRbfGains | SmcGains | PidGains] = MappingProxyType({
    "smc_rbf_paper": PaperSmcRbfGains(Lambda=(80.0, 80.0), gamma=(10.0, 10.0),
                                      nu=(10.0, 10.0), switching="sgn", Gamma=(100.0, 100.0),
                                      centres=(-3.0, -2.0, -1.0, 0.0, 1.0, 2.0, 3.0), b=8.0),
    "smc": SmcGains(Lambda=(80.0, 80.0), gamma=(10.0, 10.0), nu=(10.0, 10.0),
                    switching="sgn"),
    "pid": PidGains(Kp=(1200.0, 900.0), Ki=(800.0, 600.0), Kd=(35.0, 17.0)),
})


def _no_mass_matrix(q: Any) -> Any:
    raise ValueError("controllers: no mass_matrix was given to the model")


def make_controller(name: str, gains: Mapping[str, Any] | SmcGains | PidGains | None,
                    reference: Reference | object,
                    model: NominalModel | MassMatrixFn | None,
                    dt_s: float, *, gravity: GravityFn | None = None) -> Controller:
    """Build controller ``name``: a built-in of :data:`NAMES` ("smc_rbf_paper", "smc_rbf",
    "smc", "pid"), an entry point or ``module:Class`` (hil/controllers/registry.py).

    Parameters
    ----------
    name
        Which controller.
    gains
        A mapping (e.g. from YAML; missing keys take the dataclass defaults, unknown keys are
        rejected with ``ValueError("controllers.<name>.<key> ...")``) or a gains dataclass of
        the right type.
    reference
        The inertial reference (``StepReference``, ``HoldReference``, ...).
    model
        Nominal model (``mass_matrix`` required for the SMCs; may be None for "pid" without
        gravity feed-forward), or a bare ``mass_matrix(q)`` callable.
    dt_s
        Nominal loop period, s, > 0.
    gravity
        Gravity callable ``G(q)`` when ``model`` is a bare callable (or None); it is used
        only where the gains ask for ``gravity_ff``.
    """
    if model is not None and not isinstance(model, NominalModel):
        model = NominalModel(mass_matrix=model, gravity=gravity)
    elif gravity is not None:
        if model is None:
            model = NominalModel(mass_matrix=_no_mass_matrix, gravity=gravity)
        elif model.gravity is None:
            model = dataclasses.replace(model, gravity=gravity)
        else:
            raise ValueError("controllers: gravity given twice (model.gravity and gravity=)")
    e = entry(name)
    if isinstance(dt_s, bool) or not isinstance(dt_s, (int, float)) or not dt_s > 0:
        raise ValueError(f"controllers.dt_s must be > 0, got {dt_s!r}")
    g = gains_from_dict(name, gains) if gains is None or isinstance(gains, Mapping) else gains
    # plain SMC is the ablation: it must not be handed a network's gains by mistake
    if e.gains is None:
        if g is not None:
            raise TypeError(f"controllers.{name} takes no gains, got {type(g).__name__}")
    elif not isinstance(g, e.gains) or (name == "smc" and isinstance(g, (SmcRbfGains,
                                                                          PaperSmcRbfGains))):
        raise TypeError(f"controllers.{name} needs {e.gains.__name__}, got {type(g).__name__}")
    if e.needs_mass_matrix and (model is None or model.mass_matrix is _no_mass_matrix):
        raise ValueError(f"controllers.{name} needs a model with mass_matrix, got None")
    return e.build(g, reference, model, dt_s)
