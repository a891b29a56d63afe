"""Physical ranges of the wire, read from the DBC, and the helpers that clip or wrap to them.

``encode`` never clips; callers that want clipping call these first and learn whether they
had to.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from .catalogue import physical_range, resolution
from .errors import NonFiniteError

#: (min, max) joint-side torque a DSP_TorqueCmd can carry, N·m.
TORQUE_RANGE_NM: tuple[float, float] = physical_range("DSP_TorqueCmd", "tau_az_nm")
#: (min, max) gyro rate a PLANT_Rates can carry, rad/s.
RATE_RANGE_RAD_S: tuple[float, float] = physical_range("PLANT_Rates", "omega_az_rad_s")
#: Encoder angles are circular over [-pi, pi): (-pi, pi), the upper end excluded.
ANGLE_RANGE_RAD: tuple[float, float] = (-math.pi, math.pi)
#: One count of each physical signal.
TORQUE_RESOLUTION_NM: float = resolution("DSP_TorqueCmd", "tau_az_nm")
RATE_RESOLUTION_RAD_S: float = resolution("PLANT_Rates", "omega_az_rad_s")
ANGLE_RESOLUTION_RAD: float = resolution("PLANT_Angles", "q_az_rad")


class SaturatedTorque(NamedTuple):
    """Result of :func:`saturate_torque`: the clipped pair and whether either was clipped."""

    tau_az_nm: float
    tau_el_nm: float
    clipped: bool


def _clip(value: float, lo: float, hi: float, name: str) -> float:
    if math.isnan(value):
        raise NonFiniteError(f"{name} must not be NaN")
    return lo if value < lo else hi if value > hi else value


def saturate_torque(tau_az_nm: float, tau_el_nm: float) -> SaturatedTorque:
    """Clip a torque pair to :data:`TORQUE_RANGE_NM` (infinities clip, NaN raises).

    Raises
    ------
    NonFiniteError
        If either torque is NaN (there is no sensible value to clip it to).
    """
    lo, hi = TORQUE_RANGE_NM
    az = _clip(float(tau_az_nm), lo, hi, "tau_az_nm")
    el = _clip(float(tau_el_nm), lo, hi, "tau_el_nm")
    return SaturatedTorque(az, el, az != tau_az_nm or el != tau_el_nm)


def saturate_rate(omega_rad_s: float) -> tuple[float, bool]:
    """Clip a gyro rate to :data:`RATE_RANGE_RAD_S` (a saturated gyro); (value, clipped)."""
    lo, hi = RATE_RANGE_RAD_S
    value = _clip(float(omega_rad_s), lo, hi, "omega_rad_s")
    return value, value != omega_rad_s


def wrap_angle_rad(angle_rad: float) -> float:
    """``angle_rad`` wrapped into [-pi, pi) (encoders are absolute over one turn).

    Raises
    ------
    NonFiniteError
        If the angle is NaN or infinite.
    """
    if not math.isfinite(angle_rad):
        raise NonFiniteError(f"angle must be finite, got {angle_rad!r}")
    if -math.pi <= angle_rad < math.pi:
        return float(angle_rad)
    wrapped = (angle_rad + math.pi) % (2.0 * math.pi) - math.pi
    return wrapped if wrapped < math.pi else -math.pi


__all__ = [
    "ANGLE_RANGE_RAD",
    "ANGLE_RESOLUTION_RAD",
    "RATE_RANGE_RAD_S",
    "RATE_RESOLUTION_RAD_S",
    "SaturatedTorque",
    "TORQUE_RANGE_NM",
    "TORQUE_RESOLUTION_NM",
    "saturate_rate",
    "saturate_torque",
    "wrap_angle_rad",
]
