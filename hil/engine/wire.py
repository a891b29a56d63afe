"""What the CAN frames do to the numbers, on arrays: hil.loop.wire for N runs.

Vectorised copies of :func:`hil.loop.wire.through_wire` (the measurement: angles wrapped
into [-π, π) and rounded to the PLANT_Angles resolution with the circular wrap at +π,
rates saturated to the PLANT_Rates range and rounded) and of
:func:`hil.loop.wire.command_through_wire` (the command: saturated to the DSP_TorqueCmd
range and rounded). Rounding is half to even (``numpy.rint``, as Python's ``round`` in
protocol's generated quantizers); the scales, ranges and widths are read from the DBC
through protocol's public API. Held equal to the scalar functions, bit for bit, by
tests/engine/test_loop.py.

A NaN passes through (the scalar functions raise ``NonFiniteError``): a run whose plant
has diverged is scored as diverged, it does not stop the other runs of its batch.
"""

from __future__ import annotations

import math

import numpy as np

import protocol

__all__ = ["command_through_wire", "through_wire"]


def _signal(message: str, name: str) -> tuple[float, int]:
    sig = protocol.layouts()[message].signal(name)
    if sig.offset:  # pragma: no cover - the DBC has none; the copy would need it
        raise ValueError(f"{message}.{name}: offset {sig.offset} not supported")
    return float(sig.scale), int(sig.length)


_ANGLE = [_signal("PLANT_Angles", f"q_{ax}_rad") for ax in ("az", "el")]
_RATE = [_signal("PLANT_Rates", f"omega_{ax}_rad_s")[0] for ax in ("az", "el")]
_TORQUE = [_signal("DSP_TorqueCmd", f"tau_{ax}_nm")[0] for ax in ("az", "el")]


def _wrap(angle_rad: np.ndarray) -> np.ndarray:
    """protocol.wrap_angle_rad on an array."""
    inside = (angle_rad >= -math.pi) & (angle_rad < math.pi)
    if inside.all():
        return angle_rad
    wrapped = np.mod(angle_rad + math.pi, 2.0 * math.pi) - math.pi
    wrapped = np.where(wrapped < math.pi, wrapped, -math.pi)
    return np.where(inside, angle_rad, wrapped)


def _angle(angle_rad: np.ndarray, scale: float, bits: int) -> np.ndarray:
    half = float(1 << (bits - 1))
    raw = np.rint(_wrap(angle_rad) / scale)
    raw = np.where(raw >= half, raw - 2.0 * half, raw)  # +π is the same angle as −π
    return raw * scale


def through_wire(q_az_rad: np.ndarray, q_el_rad: np.ndarray, omega_az_rad_s: np.ndarray,
                 omega_el_rad_s: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The measurement of every run as the DSP reconstructs it from the two frames."""
    lo, hi = protocol.RATE_RANGE_RAD_S
    return (_angle(q_az_rad, *_ANGLE[0]), _angle(q_el_rad, *_ANGLE[1]),
            np.rint(np.clip(omega_az_rad_s, lo, hi) / _RATE[0]) * _RATE[0],
            np.rint(np.clip(omega_el_rad_s, lo, hi) / _RATE[1]) * _RATE[1])


def command_through_wire(tau_az_nm: np.ndarray, tau_el_nm: np.ndarray
                         ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every run's command as the plant receives it, and which runs were clipped."""
    lo, hi = protocol.TORQUE_RANGE_NM
    az = np.clip(tau_az_nm, lo, hi)
    el = np.clip(tau_el_nm, lo, hi)
    clipped = (az != tau_az_nm) | (el != tau_el_nm)
    return (np.rint(az / _TORQUE[0]) * _TORQUE[0], np.rint(el / _TORQUE[1]) * _TORQUE[1],
            clipped)
