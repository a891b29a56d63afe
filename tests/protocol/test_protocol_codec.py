"""The codec: round trips, byte identity with cantools, quantize, encode-side rejections."""

from __future__ import annotations

import math
from dataclasses import fields, replace

import can
import pytest
from conftest import cantools_encode, cantools_signals
from hypothesis import given, settings
from hypothesis import strategies as st
from strategies import angles, circular_angles, commands, frames, rates, statuses

import protocol

LOW_TICK_BITS = {
    protocol.MeasurementAngles: ("tick", 8),
    protocol.MeasurementRates: ("tick", 12),
    protocol.TorqueCommand: ("tick_echo", 16),
    protocol.Status: ("tick", 16),
}


def with_low_tick(frame: protocol.Frame) -> protocol.Frame:
    field, bits = LOW_TICK_BITS[type(frame)]
    return replace(frame, **{field: getattr(frame, field) & ((1 << bits) - 1)})


@pytest.mark.parametrize(
    "strategy", [angles, rates, commands, statuses], ids=["angles", "rates", "command", "status"]
)
def test_round_trip_every_frame(strategy: st.SearchStrategy[protocol.Frame]) -> None:
    @settings(max_examples=300, deadline=None)
    @given(strategy)
    def check(frame: protocol.Frame) -> None:
        msg = protocol.encode(frame)
        assert msg.dlc == 8 and len(msg.data) == 8
        assert not msg.is_extended_id and not msg.is_remote_frame and not msg.is_fd
        decoded = protocol.decode(msg)
        assert decoded == with_low_tick(protocol.quantize(frame))
        assert protocol.encode(decoded).data == msg.data
        assert protocol.quantize(protocol.quantize(frame)) == protocol.quantize(frame)

    check()


@settings(max_examples=2000, deadline=None)
@given(frames)
def test_encode_is_byte_identical_to_cantools(db, frame: protocol.Frame) -> None:
    assert bytes(protocol.encode(frame).data) == cantools_encode(db, frame)


@settings(max_examples=2000, deadline=None)
@given(frames)
def test_decode_matches_cantools(db, frame: protocol.Frame) -> None:
    payload = cantools_encode(db, frame)
    name, _ = cantools_signals(frame)
    expected = db.decode_message(name, payload, decode_choices=False)
    msg = can.Message(arbitration_id=db.get_message_by_name(name).frame_id, data=payload,
                      is_extended_id=False)
    ours = protocol.decode(msg)
    _, ours_signals = cantools_signals(ours)
    ours_signals.pop("crc")
    for signal, value in ours_signals.items():
        assert value == expected[signal], signal


@settings(max_examples=500, deadline=None)
@given(frames)
def test_quantize_error_is_at_most_half_a_count(frame: protocol.Frame) -> None:
    q = protocol.quantize(frame)
    name = protocol.message_name(frame)
    for f in fields(frame):
        value = getattr(frame, f.name)
        if isinstance(value, float):
            scale = protocol.layouts()[name].signal(f.name).scale
            assert abs(getattr(q, f.name) - value) <= scale / 2 * (1 + 1e-9)


@settings(max_examples=500, deadline=None)
@given(circular_angles, st.integers(0, 10**6))
def test_angles_are_circular_over_minus_pi_to_pi(angle: float, tick: int) -> None:
    frame = protocol.MeasurementAngles(tick, angle, -angle if angle > -math.pi else 0.0)
    q = protocol.decode(protocol.encode(frame))
    err = math.remainder(q.q_az_rad - angle, 2 * math.pi)
    assert abs(err) <= protocol.ANGLE_RESOLUTION_RAD / 2 * (1 + 1e-9)
    assert -math.pi <= q.q_az_rad < math.pi


def test_pi_is_sent_as_minus_pi() -> None:
    almost_pi = math.pi - protocol.ANGLE_RESOLUTION_RAD / 4
    q = protocol.quantize(protocol.MeasurementAngles(0, almost_pi, 0.0))
    assert q.q_az_rad == -math.pi


def test_known_bytes() -> None:
    # Hand-checked: counter 3, mode 1 -> byte 1 = 0x13; 1000 N·m = 500 counts = 0x01f4;
    # -2000 N·m = -1000 counts = 0xfc18; tick_echo 1234 = 0x04d2.
    msg = protocol.encode(protocol.TorqueCommand(1234, protocol.Mode.ENABLE, 1000.0, -2000.0, 3))
    assert msg.arbitration_id == 0x100
    assert bytes(msg.data)[1:] == bytes([0x13, 0xF4, 0x01, 0x18, 0xFC, 0xD2, 0x04])


def test_fast_message_equals_a_constructed_one() -> None:
    msg = protocol.encode(protocol.MeasurementRates(7, 0.5, -0.5))
    ref = can.Message(arbitration_id=0x201, data=bytes(msg.data), is_extended_id=False, dlc=8)
    assert msg.equals(ref, timestamp_delta=None)
    for slot in set(can.Message.__slots__) - {"__weakref__"}:
        assert getattr(msg, slot) == getattr(ref, slot), slot
    assert isinstance(msg.data, bytearray)


VALID = {
    "angles": protocol.MeasurementAngles(5, 0.1, 0.2),
    "rates": protocol.MeasurementRates(5, 0.1, 0.2),
    "command": protocol.TorqueCommand(5, protocol.Mode.ENABLE, 10.0, 20.0, 1),
    "status": protocol.Status(protocol.Node.PLANT, protocol.State.IDLE, protocol.FaultFlags(0), 5),
}
BAD = [
    ("angles", {"q_az_rad": math.nan}, protocol.NonFiniteError),
    ("angles", {"q_el_rad": math.inf}, protocol.NonFiniteError),
    ("angles", {"q_az_rad": 3.2}, protocol.EncodeRangeError),
    ("angles", {"q_az_rad": -3.15}, protocol.EncodeRangeError),
    ("angles", {"tick": -1}, protocol.EncodeRangeError),
    ("angles", {"tick": 1.5}, protocol.EncodeError),
    ("rates", {"omega_az_rad_s": 2.63}, protocol.EncodeRangeError),
    ("rates", {"omega_el_rad_s": -math.inf}, protocol.NonFiniteError),
    ("command", {"tau_az_nm": 65002.0}, protocol.EncodeRangeError),
    ("command", {"tau_el_nm": math.nan}, protocol.NonFiniteError),
    ("command", {"counter": 16}, protocol.EncodeRangeError),
    ("command", {"mode": 3}, protocol.EncodeRangeError),
    ("command", {"tau_az_nm": "1"}, protocol.EncodeError),
    ("status", {"state": 4}, protocol.EncodeRangeError),
    ("status", {"fault_flags": 1 << 16}, protocol.EncodeRangeError),
    ("status", {"node": 7}, protocol.EncodeError),
]


@pytest.mark.parametrize(("kind", "change", "error"), BAD)
def test_encode_and_quantize_reject(kind: str, change: dict, error: type) -> None:
    frame = replace(VALID[kind], **change)
    with pytest.raises(error) as info:
        protocol.encode(frame)
    assert isinstance(info.value, protocol.EncodeError)
    with pytest.raises(error):
        protocol.quantize(frame)


@pytest.mark.parametrize("thing", [None, 3, "frame", object(), can.Message()])
def test_encode_rejects_non_frames(thing: object) -> None:
    with pytest.raises(protocol.EncodeError):
        protocol.encode(thing)  # type: ignore[arg-type]


def test_encode_accepts_plain_ints_and_numpy_scalars() -> None:
    np = pytest.importorskip("numpy")
    frame = protocol.TorqueCommand(np.int64(9), 1, np.float64(3.0), 4, np.int32(2))
    decoded = protocol.decode(protocol.encode(frame))
    assert decoded == protocol.TorqueCommand(9, protocol.Mode.ENABLE, 4.0, 4.0, 2)
    assert isinstance(decoded.mode, protocol.Mode)


def test_saturate_torque_clips_and_says_so() -> None:
    lo, hi = protocol.TORQUE_RANGE_NM
    assert protocol.saturate_torque(100.0, -200.0) == (100.0, -200.0, False)
    assert protocol.saturate_torque(1e6, -math.inf) == (hi, lo, True)
    with pytest.raises(protocol.NonFiniteError):
        protocol.saturate_torque(math.nan, 0.0)
    sat = protocol.saturate_torque(7e4, 0.0)
    protocol.encode(protocol.TorqueCommand(0, protocol.Mode.ENABLE, sat.tau_az_nm, 0.0, 0))


@given(st.floats(-1e6, 1e6, allow_nan=False))
def test_wrap_angle_gives_an_encodable_angle(angle: float) -> None:
    wrapped = protocol.wrap_angle_rad(angle)
    assert -math.pi <= wrapped < math.pi
    assert abs(math.remainder(wrapped - angle, 2 * math.pi)) < 1e-9 * max(1.0, abs(angle))
    protocol.encode(protocol.MeasurementAngles(0, wrapped, wrapped))


def test_decode_returns_enums() -> None:
    status = protocol.decode(protocol.encode(VALID["status"]))
    assert isinstance(status.state, protocol.State)
    assert isinstance(status.fault_flags, protocol.FaultFlags)
    assert status.node is protocol.Node.PLANT


def test_frames_are_frozen() -> None:
    frame = protocol.decode(protocol.encode(VALID["angles"]))
    with pytest.raises(AttributeError):
        frame.tick = 3  # type: ignore[misc]
    assert hash(frame) == hash(protocol.MeasurementAngles(5, frame.q_az_rad, frame.q_el_rad))
