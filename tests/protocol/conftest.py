"""Shared helpers for the protocol tests: an independent mapping frame -> cantools signals."""

from __future__ import annotations

import cantools
import pytest
from cantools.autosar.end_to_end import apply_profile2_crc

import protocol


@pytest.fixture(scope="session")
def db() -> cantools.database.can.Database:
    return cantools.database.load_file(protocol.dbc_path(), strict=True)


def cantools_signals(frame: protocol.Frame) -> tuple[str, dict[str, float]]:
    """(message name, signal dict with crc 0), written here independently of the codec."""
    if isinstance(frame, protocol.MeasurementAngles):
        return "PLANT_Angles", {
            "crc": 0,
            "counter": frame.tick & 0xF,
            "tick_hi": (frame.tick >> 4) & 0xF,
            "q_az_rad": frame.q_az_rad,
            "q_el_rad": frame.q_el_rad,
        }
    if isinstance(frame, protocol.MeasurementRates):
        return "PLANT_Rates", {
            "crc": 0,
            "counter": frame.tick & 0xF,
            "omega_az_rad_s": frame.omega_az_rad_s,
            "omega_el_rad_s": frame.omega_el_rad_s,
            "tick": frame.tick & 0xFFF,
        }
    if isinstance(frame, protocol.TorqueCommand):
        return "DSP_TorqueCmd", {
            "crc": 0,
            "counter": frame.counter,
            "mode": int(frame.mode),
            "tau_az_nm": frame.tau_az_nm,
            "tau_el_nm": frame.tau_el_nm,
            "tick_echo": frame.tick_echo & 0xFFFF,
        }
    name = "PLANT_Status" if frame.node == protocol.Node.PLANT else "DSP_Status"
    return name, {
        "crc": 0,
        "counter": frame.counter,
        "state": int(frame.state),
        "fault_flags": int(frame.fault_flags),
        "tick": frame.tick & 0xFFFF,
    }


def cantools_encode(db: cantools.database.can.Database, frame: protocol.Frame) -> bytes:
    """The payload cantools builds for ``frame``, CRC applied by cantools' Profile 2."""
    name, signals = cantools_signals(frame)
    payload = db.encode_message(name, signals, strict=True)
    data_ids = protocol.layouts()[name].data_ids
    crc_applied = apply_profile2_crc(payload, data_ids[payload[1] & 0xF])
    assert crc_applied is not None
    return bytes(crc_applied)
