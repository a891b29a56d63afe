"""The CAN wire between the plant model and the stabilizer DSP.

The frame catalogue is ``protocol/stabilizer.dbc`` (the single source of truth); this
package is its codec: frozen dataclasses in SI units, ``encode`` / ``decode`` /
``quantize``, the ``Receiver`` (alive counters, tick unwrapping) and the error classes.
It knows nothing of physics or loops and never imports ``plant`` or ``hil``.
"""

from .catalogue import database, dbc_path, layouts
from .codec import decode, encode, generated_source, message_name, quantize
from .e2e import next_counter
from .errors import (
    CounterError,
    CounterJumpError,
    CounterRepeatError,
    CrcError,
    DecodeError,
    DlcError,
    EncodeError,
    EncodeRangeError,
    FrameTypeError,
    NonFiniteError,
    ProtocolError,
    RangeError,
    UnknownIdError,
)
from .frames import (
    FaultFlags,
    Frame,
    MeasurementAngles,
    MeasurementRates,
    Mode,
    Node,
    State,
    Status,
    TorqueCommand,
)
from .limits import (
    ANGLE_RANGE_RAD,
    ANGLE_RESOLUTION_RAD,
    RATE_RANGE_RAD_S,
    RATE_RESOLUTION_RAD_S,
    TORQUE_RANGE_NM,
    TORQUE_RESOLUTION_NM,
    SaturatedTorque,
    saturate_rate,
    saturate_torque,
    wrap_angle_rad,
)
from .receiver import Receiver

__all__ = [
    "next_counter",
    "ANGLE_RANGE_RAD",
    "ANGLE_RESOLUTION_RAD",
    "CounterError",
    "CounterJumpError",
    "CounterRepeatError",
    "CrcError",
    "DecodeError",
    "DlcError",
    "EncodeError",
    "EncodeRangeError",
    "FaultFlags",
    "Frame",
    "FrameTypeError",
    "MeasurementAngles",
    "MeasurementRates",
    "Mode",
    "Node",
    "NonFiniteError",
    "ProtocolError",
    "RATE_RANGE_RAD_S",
    "RATE_RESOLUTION_RAD_S",
    "RangeError",
    "Receiver",
    "SaturatedTorque",
    "State",
    "Status",
    "TORQUE_RANGE_NM",
    "TORQUE_RESOLUTION_NM",
    "TorqueCommand",
    "UnknownIdError",
    "database",
    "dbc_path",
    "decode",
    "encode",
    "generated_source",
    "layouts",
    "message_name",
    "quantize",
    "saturate_rate",
    "saturate_torque",
    "wrap_angle_rad",
]
