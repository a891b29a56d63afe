"""The batched twin of every controller of hil/controllers/registry.py, by the same name.

hil/controllers/registry.py stays the one list of controller names; this maps each name to
the class that runs it on N runs at once. A controller without a batched twin (an outside
one, or a built-in whose row says ``batched=False``) runs in a sweep through the scalar
reference (hil/engine/runner.py falls back to it, case by case, and the campaign
says so once); tests/engine/test_controllers.py checks that the twins here are
exactly the built-ins whose row says ``batched``.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from types import MappingProxyType
from typing import Any

from hil.config.preset import Preset
from hil.config.scenarios import Scenario
from hil.controllers import registry
from hil.errors import ConfigError
from hil.run import factory

from .base import BatchController
from .model import BatchNominalMass
from .pid import BatchPid
from .smc import BatchPlainSmc
from .smc_rbf import BatchSmcRbfNet
from .smc_rbf_paper import BatchPaperSmcRbf

__all__ = ["BATCHED", "has_batched_twin", "make_batch_controller"]


def has_batched_twin(name: str) -> bool:
    """Whether controller ``name`` runs in the batched engine (else: the scalar one)."""
    return name in BATCHED


def _sliding(cls: type) -> Callable[[Any, int, Preset, str], BatchController]:
    def build(scalar: Any, n: int, preset: Preset, kernel: str) -> BatchController:
        # the DSP's model, not the plant
        return cls(scalar, n, BatchNominalMass(preset.model), kernel)
    return build


def _pid(scalar: Any, n: int, preset: Preset, kernel: str) -> BatchController:
    return BatchPid(scalar, n)  # numpy: a handful of operations a tick


#: name -> (scalar controller of that name, runs, preset, kernel) -> its batched twin
BATCHED: Mapping[str, Callable[[Any, int, Preset, str], BatchController]] = MappingProxyType({
    "smc_rbf_paper": _sliding(BatchPaperSmcRbf),
    "smc_rbf": _sliding(BatchSmcRbfNet),
    "smc": _sliding(BatchPlainSmc),
    "pid": _pid,
})


def make_batch_controller(preset: Preset, scenario: Scenario, name: str,
                          n: int, kernel: str = "auto") -> BatchController:
    """Controller ``name`` with the preset's gains for this scenario, for ``n`` runs;
    ``kernel`` "numpy", "c" or "auto" (smc and smc_rbf have a C law, .native).

    The scalar controller is built by :func:`hil.run.factory.make_controller` (the one
    ``hil sim`` runs); the batched twin copies it.
    """
    build = BATCHED.get(name)
    if build is None:
        known = ", ".join(n for n in registry.NAMES if n in BATCHED)
        raise ConfigError(f"controller {name!r} has no batched twin (batched: {known}); "
                          "run it with engine: scalar")
    return build(factory.make_controller(preset, scenario, name), n, preset, kernel)
