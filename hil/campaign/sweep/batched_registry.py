"""The batched twin of every controller of hil/controllers/registry.py, by the same name.

hil/controllers/registry.py stays the one list of controller names; this maps each name to
the class that runs it on N runs at once. A controller without a batched twin runs in a
sweep only with ``engine: scalar`` (tests/campaign/test_batched_controllers.py checks that
every registered name has one). Adding a controller is one module and one entry here.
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

from .batched_base import BatchController
from .batched_model import batch_nominal_model
from .batched_pid import BatchPid
from .batched_smc import BatchSmcRbf

__all__ = ["BATCHED", "make_batch_controller"]


def _smc(scalar: Any, n: int, preset: Preset) -> BatchController:
    return BatchSmcRbf(scalar, n, batch_nominal_model(preset.plant))


def _pid(scalar: Any, n: int, preset: Preset) -> BatchController:
    return BatchPid(scalar, n)


#: name -> (scalar controller of that name, runs, preset) -> its batched twin
BATCHED: Mapping[str, Callable[[Any, int, Preset], BatchController]] = MappingProxyType({
    "smc_rbf": _smc,
    "smc": _smc,
    "pid": _pid,
})


def make_batch_controller(preset: Preset, scenario: Scenario, name: str,
                          n: int) -> BatchController:
    """Controller ``name`` with the preset's gains for this scenario, for ``n`` runs.

    The scalar controller is built by :func:`hil.run.factory.make_controller` (the one
    ``hil sim`` runs); the batched twin copies it.
    """
    build = BATCHED.get(name)
    if build is None:
        known = ", ".join(n for n in registry.NAMES if n in BATCHED)
        raise ConfigError(f"controller {name!r} has no batched twin (batched: {known}); "
                          "run it with engine: scalar")
    return build(factory.make_controller(preset, scenario, name), n, preset)
