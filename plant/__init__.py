"""Physics of the gun stabilizer: Eq. 1 of the paper with actuators, hull motion, sensors.

Pure numpy/scipy/stdlib; never imports ``hil`` or ``protocol``. See docs/plant.md.
"""

from plant.params import BENCH, PAPER, PlantParams, params_from_dict
from plant.plant import Measurement, Plant, PlantTruth

__all__ = ["BENCH", "PAPER", "Measurement", "Plant", "PlantParams", "PlantTruth",
           "params_from_dict"]
