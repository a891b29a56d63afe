"""N plants stepped at once on numpy arrays, for Monte-Carlo runs and parameter spreads.

- :mod:`plant.batch.batch_plant`: :class:`BatchPlant` (state, actuators, end stops, sensors:
  the functions :class:`plant.Plant` uses, on arrays), :class:`BatchMeasurement`,
  :class:`BatchTruth` (the fields of :class:`plant.Measurement` / :class:`plant.PlantTruth`).
- :mod:`plant.batch.kernel`: :class:`Rk4Kernel`, the fused numpy copy of
  :func:`plant.dynamics.rk4_step` (tests/plant/test_plant_batch_kernel.py holds them equal).
- :mod:`plant.batch.hull`: :class:`HullMotionBatch` (one hull per plant) and
  :func:`road_hull_motions`.
- :mod:`plant.batch.spread`: :func:`spread_params`.
"""

from plant.batch.batch_plant import BatchMeasurement, BatchPlant, BatchTruth
from plant.batch.hull import HullMotionBatch, road_hull_motions
from plant.batch.kernel import Rk4Kernel
from plant.batch.spread import spread_params

__all__ = ["BatchMeasurement", "BatchPlant", "BatchTruth", "HullMotionBatch", "Rk4Kernel",
           "road_hull_motions", "spread_params"]
