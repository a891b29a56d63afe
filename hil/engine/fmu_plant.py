"""Sweep cases with an FMU as the plant (the ``plant_fmu`` and ``plant_map`` factors).

The batched engine has no FMU plant (a BatchPlant is the built-in plant's physics, N lanes
at once); a case with ``plant_fmu`` runs on the scalar loop one by one, as a controller
without a C port does, and the sweep says so once (engine.fallback_notes). The FMU
is checked (hil.fmi.plant_fmu.load_plant_fmu) once per process, file, map and rate.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path
from typing import Any

__all__ = ["FALLBACK_PREFIX", "check_fmu_factors", "fmu_source"]

#: scalar_fallback's key of the cases of one FMU (the others are controller names)
FALLBACK_PREFIX = "plant_fmu "


@lru_cache(maxsize=16)
def fmu_source(path: str, map_path: str | None, dt_s: float) -> Any:
    """The checked FMU (hil.fmi.plant_fmu.FmuSource); ConfigError (one line) if it cannot
    serve."""
    from hil.fmi.plant_fmu import load_plant_fmu

    return load_plant_fmu(Path(path), Path(map_path) if map_path else None, dt_s)


def check_fmu_factors(values: dict[str, Any], dt_s: float) -> None:
    """A case's FMU factors: the FMU serves at the case's tick, and no factor that scales
    the built-in plant (mismatch, gyro noise) is set with it; ValueError if not."""
    fmu, map_path = values.get("plant_fmu"), values.get("plant_map")
    if fmu is None:
        if map_path is not None:
            raise ValueError("plant_map is for plant_fmu (it maps an FMU's variables)")
        return
    scaled = [k for k, v in values.items()
              if (k == "mismatch" and v is not None)
              or (k.startswith("mismatch.") and v != 1.0)
              or (k == "gyro_noise_scale" and v != 1.0)]
    if scaled:
        raise ValueError(f"{scaled[0]} scales the built-in plant; with plant_fmu it would be "
                         "ignored")
    from hil.errors import ConfigError

    try:
        fmu_source(fmu, map_path, dt_s)
    except ConfigError as exc:
        raise ValueError(f"plant_fmu {str(exc).removeprefix('--plant-fmu ')}") from None
