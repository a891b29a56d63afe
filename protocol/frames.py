"""The frames as Python sees them: frozen dataclasses in SI units, and their enums.

Ticks are full integers (plant ticks of 1 ms). ``encode`` puts only their low bits on the
wire (8 bits for angles, 12 for rates, 16 for commands and status); ``decode`` returns those
low bits, and ``Receiver.accept`` unwraps them to the full tick.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum, IntFlag


class Node(IntEnum):
    """The two nodes of the DBC."""

    PLANT = 0
    DSP = 1


class Mode(IntEnum):
    """``DSP_TorqueCmd.mode``: what the plant does with the torque fields.

    DISABLED : zero torque, actuators de-energised; the torque fields are ignored (send 0).
    ENABLE : apply ``tau_az_nm`` / ``tau_el_nm``.
    REENABLE_REQUEST : ask the plant to leave SAFE_STOP (zero torque while requested); the
        plant goes SAFE_STOP -> RUNNING on the first ENABLE after it has seen this mode.
    Raw values 3..15 are invalid and rejected on decode (``RangeError``).
    """

    DISABLED = 0
    ENABLE = 1
    REENABLE_REQUEST = 2


class State(IntEnum):
    """``*_Status.state``: the sender's lifecycle state."""

    IDLE = 0
    RUNNING = 1
    SAFE_STOP = 2
    FAULT = 3


class FaultFlags(IntFlag):
    """``*_Status.fault_flags``: 16-bit bitfield, bits 11..15 reserved (sent 0, kept on decode).

    WATCHDOG : no valid frame from the peer within its timeout.
    BAD_FRAMES : too many rejected frames in a row.
    TORQUE_SATURATED : a torque demand was clipped to the actuator or wire limit.
    END_STOP : an axis is on its mechanical end stop.
    BUS_ERROR : CAN controller error-passive or bus-off seen.
    CONTROLLER_DEAD : (plant) no torque commands / DSP heartbeat.
    MEASUREMENT_LOST : (DSP) measurements missing, the controller is in its loss policy.
    OVERRUN : real-time deadline overruns.
    SENSOR_FAULT : an encoder or gyro reading is invalid.
    EMERGENCY_STOP : the emergency stop input is active.
    LATENCY : command latency (tick - tick_echo) beyond its limit.
    """

    NONE = 0
    WATCHDOG = 1 << 0
    BAD_FRAMES = 1 << 1
    TORQUE_SATURATED = 1 << 2
    END_STOP = 1 << 3
    BUS_ERROR = 1 << 4
    CONTROLLER_DEAD = 1 << 5
    MEASUREMENT_LOST = 1 << 6
    OVERRUN = 1 << 7
    SENSOR_FAULT = 1 << 8
    EMERGENCY_STOP = 1 << 9
    LATENCY = 1 << 10


@dataclass(frozen=True, slots=True)
class MeasurementAngles:
    """PLANT_Angles: relative encoder angles, rad, in [-pi, pi); alive counter = tick mod 16."""

    tick: int
    q_az_rad: float
    q_el_rad: float


@dataclass(frozen=True, slots=True)
class MeasurementRates:
    """PLANT_Rates: inertial gyro rates, rad/s; alive counter = tick mod 16."""

    tick: int
    omega_az_rad_s: float
    omega_el_rad_s: float


@dataclass(frozen=True, slots=True)
class TorqueCommand:
    """DSP_TorqueCmd: joint-side torque demands, N·m, answering measurement ``tick_echo``.

    ``counter`` is the E2E alive counter (0..15), +1 mod 16 per command sent.
    """

    tick_echo: int
    mode: Mode
    tau_az_nm: float
    tau_el_nm: float
    counter: int


@dataclass(frozen=True, slots=True)
class Status:
    """PLANT_Status (node PLANT) or DSP_Status (node DSP): the 50 ms heartbeat.

    ``tick``: PLANT, the current plant tick; DSP, the tick of the last valid measurement it
    received. ``counter`` (0..15) is +1 mod 16 per status frame of that node.
    """

    node: Node
    state: State
    fault_flags: FaultFlags
    tick: int
    counter: int = 0


Frame = MeasurementAngles | MeasurementRates | TorqueCommand | Status

__all__ = [
    "FaultFlags",
    "Frame",
    "MeasurementAngles",
    "MeasurementRates",
    "Mode",
    "Node",
    "State",
    "Status",
    "TorqueCommand",
]
