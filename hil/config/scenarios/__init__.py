"""The scenarios: what the gun is told to do and what the hull does meanwhile.

One module per scenario (step.py, road.py, replay.py), each a :class:`ScenarioKind`
registered here; the command line's scenario flags (hil/cli/common.py), the sweep's
scenario factors (hil/campaign/sweep/cases.py) and the batched excitation
(hil/engine/runner.py case_hulls) are derived from :data:`REGISTRY`. Adding a scenario is
one module plus its :func:`register` line (or a ``register`` call from outside).
"""

from __future__ import annotations

from typing import Any

from .base import (
    DEFAULT,
    REGISTRY,
    Field,
    Scenario,
    ScenarioKind,
    ScenarioSpec,
    commands_step,
    fields,
    kind,
    names,
    register,
    unregister,
    window,
)
from .replay import Replay
from .road import ROAD_CLASSES, Road
from .step import STEP_RAD, STEP_TIME_S, Step

__all__ = ["DEFAULT", "REGISTRY", "ROAD_CLASSES", "STEP_RAD", "STEP_TIME_S", "Field",
           "Scenario", "ScenarioKind", "ScenarioSpec", "build", "commands_step", "fields",
           "kind", "names", "register", "spec_from_args", "unregister", "window"]

def build(spec: ScenarioSpec, dt_s: float) -> Scenario:
    """Build the reference and the hull excitation of ``spec`` at the plant rate."""
    return kind(spec.name).build(spec, dt_s)


def spec_from_args(args: Any) -> ScenarioSpec:
    """ScenarioSpec from argparse options (hil/cli/common.py adds them): the scenario's
    own flags, each its field's default when not given."""
    k = kind(args.scenario)
    options = {}
    for f in k.fields:
        given = getattr(args, f.dest, None)
        options[f.name] = f.default if given is None else f.from_cli(given)
    return ScenarioSpec(k.name, duration_s=args.duration_s, seed=args.seed, **options)


for _k in (Step(), Road(), Replay()):
    register(_k)
