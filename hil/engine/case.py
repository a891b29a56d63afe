"""What the engine needs of one case: :class:`EngineCase` (hil.campaign.sweep.cases.Case is one).

The engine runs cases it does not define: a campaign's case (hil/campaign/sweep/cases.py)
carries its factors, key and label; the engine reads only the fields and methods below, so
it sits below hil.campaign and imports nothing of it.
"""

from __future__ import annotations

from typing import Any, Protocol

from hil.config.preset import Preset
from hil.config.scenarios import ScenarioSpec
from plant.params import PlantParams

__all__ = ["EngineCase"]


class EngineCase(Protocol):
    """One closed-loop case as the engine runs it (plain data; picklable to a worker)."""

    index: int
    controller: str
    preset: str
    scenario: str
    seed: int
    rate_hz: float
    duration_s: float
    quantize_wire: bool
    gyro_noise_scale: float
    #: (factor, value) of the scenario's own fields (hil/config/scenarios/)
    scenario_factors: tuple[tuple[str, Any], ...]
    files_digest: str
    plant_fmu: str | None  # the plant is this FMU (the scalar loop), hil/engine/fmu_plant.py
    plant_map: str | None

    def batch_key(self) -> tuple[Any, ...]:
        """The scenario fields a batch must share (hil/config/scenarios/)."""
        ...

    @property
    def key(self) -> str:
        """The case's identity in a campaign's journal."""
        ...

    @property
    def ticks(self) -> int:
        """Plant ticks of the run."""
        ...

    def factors(self) -> dict[str, Any]:
        """The case's factors, as its result row carries them."""
        ...

    def run_preset(self) -> Preset:
        """The preset the case runs (its rate applied)."""
        ...

    def scenario_spec(self) -> ScenarioSpec:
        """The scenario the case runs."""
        ...

    def plant_params(self) -> PlantParams:
        """The case's plant (its mismatch and sensor scaling applied)."""
        ...
