"""``step``: Eq. 16, 0 -> 0.2 rad azimuth and 0 -> 0.1 rad elevation at t = 2 s, to 10 s.

The metric window of Eq. 17 is 6-10 s in the paper for the road tests; we use the same
window for the step test (the paper does not say which it used there).
"""

from __future__ import annotations

from hil.controllers import StepReference

from .base import Scenario, ScenarioKind, ScenarioSpec, window

STEP_TIME_S = 2.0
STEP_RAD = (0.2, 0.1)  # Eq. 16


class Step(ScenarioKind):
    name = "step"
    help = "step: Eq. 16 step command"
    commands_step = True

    def build(self, spec: ScenarioSpec, dt_s: float) -> Scenario:
        duration = spec.duration_s or 10.0
        return Scenario(
            spec, duration, StepReference(STEP_TIME_S, STEP_RAD[0], STEP_RAD[1]), None,
            window(duration), STEP_TIME_S, STEP_RAD,
        )
