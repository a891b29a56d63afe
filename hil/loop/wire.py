"""Between physics and frames: plant measurements <-> CAN frames, torque commands.

The plant side, the software DSP and the offline simulator (with ``quantize_wire``) all go
through these few functions, so the numbers they see are the same to the last bit.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import protocol
from hil.controllers import MeasurementLike


class TickedMeasurement(MeasurementLike, Protocol):
    """A measurement that knows its tick: ``plant.Measurement`` and :class:`WireMeasurement`."""

    tick: int


@dataclass(frozen=True)
class WireMeasurement:
    """A measurement as the DSP sees it: what the two plant frames of one tick carry."""

    tick: int
    q_az_rad: float
    q_el_rad: float
    omega_az_rad_s: float
    omega_el_rad_s: float


def measurement_frames(
    meas: TickedMeasurement,
) -> tuple[protocol.MeasurementAngles, protocol.MeasurementRates]:
    """The PLANT_Angles and PLANT_Rates frames of a plant.Measurement."""
    tick = meas.tick
    return (
        protocol.MeasurementAngles(
            tick=tick,
            q_az_rad=protocol.wrap_angle_rad(meas.q_az_rad),
            q_el_rad=protocol.wrap_angle_rad(meas.q_el_rad),
        ),
        protocol.MeasurementRates(
            tick=tick,
            omega_az_rad_s=protocol.saturate_rate(meas.omega_az_rad_s)[0],
            omega_el_rad_s=protocol.saturate_rate(meas.omega_el_rad_s)[0],
        ),
    )


def from_frames(
    angles: protocol.MeasurementAngles, rates: protocol.MeasurementRates
) -> WireMeasurement:
    """What the DSP reconstructs from the two frames of one tick."""
    return WireMeasurement(
        tick=rates.tick,
        q_az_rad=angles.q_az_rad,
        q_el_rad=angles.q_el_rad,
        omega_az_rad_s=rates.omega_az_rad_s,
        omega_el_rad_s=rates.omega_el_rad_s,
    )


def through_wire(meas: TickedMeasurement) -> WireMeasurement:
    """``meas`` rounded exactly as the two frames round it (no bytes, no bus)."""
    angles, rates = measurement_frames(meas)
    return from_frames(protocol.quantize(angles), protocol.quantize(rates))


def command_frame(
    tau: tuple[float, float], tick_echo: int, mode: int, counter: int
) -> tuple[protocol.TorqueCommand, bool]:
    """The DSP_TorqueCmd for ``tau`` (saturated to the wire range) answering ``tick_echo``.

    Raises protocol.NonFiniteError for a NaN torque (a controller that failed).
    """
    az, el, clipped = protocol.saturate_torque(tau[0], tau[1])
    frame = protocol.TorqueCommand(
        tick_echo=tick_echo, mode=mode, tau_az_nm=az, tau_el_nm=el, counter=counter
    )
    return frame, clipped


def command_through_wire(tau: tuple[float, float]) -> tuple[tuple[float, float], bool]:
    """``tau`` as the plant receives it (saturated, rounded), and whether it was clipped."""
    frame, clipped = command_frame(tau, 0, int(protocol.Mode.ENABLE), 0)
    q = protocol.quantize(frame)
    return (q.tau_az_nm, q.tau_el_nm), clipped
