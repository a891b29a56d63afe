"""The measurement a controller's ``update`` reads (hil.controllers.base.MeasurementLike),
as the controller tests build it by hand: one definition for every test file."""

from __future__ import annotations

from typing import NamedTuple


class Meas(NamedTuple):
    q_az_rad: float
    q_el_rad: float
    omega_az_rad_s: float
    omega_el_rad_s: float
