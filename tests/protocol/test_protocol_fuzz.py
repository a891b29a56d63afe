"""Seeded fuzz: 100 000 random frames are either frames or ProtocolError, never else."""

from __future__ import annotations

import random

import can
import pytest

import protocol

OUR_IDS = [layout.frame_id for layout in protocol.layouts().values()]
N_FRAMES = 100_000


def random_message(rng: random.Random) -> can.Message:
    roll = rng.random()
    if roll < 0.5:
        arbitration_id = rng.choice(OUR_IDS)
    elif roll < 0.9:
        arbitration_id = rng.randrange(0x800)
    else:
        arbitration_id = rng.randrange(1 << 29)
    dlc = 8 if rng.random() < 0.5 else rng.randrange(9)
    length = dlc if rng.random() < 0.9 else rng.randrange(9)
    return can.Message(
        arbitration_id=arbitration_id,
        data=rng.randbytes(length),
        dlc=dlc,
        is_extended_id=arbitration_id > 0x7FF or rng.random() < 0.03,
        is_remote_frame=rng.random() < 0.05,
        is_error_frame=rng.random() < 0.05,
        is_fd=rng.random() < 0.03,
    )


def random_valid_frame(rng: random.Random) -> protocol.Frame:
    kind = rng.randrange(4)
    tick = rng.randrange(1 << 32)
    if kind == 0:
        return protocol.MeasurementAngles(tick, rng.uniform(-3.14, 3.14), rng.uniform(-3.14, 3.14))
    if kind == 1:
        return protocol.MeasurementRates(tick, rng.uniform(-2.6, 2.6), rng.uniform(-2.6, 2.6))
    if kind == 2:
        return protocol.TorqueCommand(
            tick, rng.randrange(3), rng.uniform(-6.5e4, 6.5e4), rng.uniform(-6.5e4, 6.5e4),
            rng.randrange(16),
        )
    return protocol.Status(
        protocol.Node(rng.randrange(2)), rng.randrange(4), rng.randrange(1 << 16), tick,
        rng.randrange(16),
    )


@pytest.mark.slow
def test_random_frames_decode_or_raise_protocol_error() -> None:
    rng = random.Random(20240613)
    decoded = 0
    reasons: dict[str, int] = {}
    for _ in range(N_FRAMES):
        msg = random_message(rng)
        try:
            protocol.decode(msg)
            decoded += 1
        except protocol.ProtocolError as exc:
            reasons[exc.reason] = reasons.get(exc.reason, 0) + 1
    assert sum(reasons.values()) + decoded == N_FRAMES
    assert {"bad_crc", "wrong_dlc", "unknown_id", "remote_or_error_frame"} <= set(reasons)


@pytest.mark.slow
def test_one_corrupted_byte_is_always_caught_by_the_crc() -> None:
    rng = random.Random(7)
    for _ in range(N_FRAMES // 2):
        msg = protocol.encode(random_valid_frame(rng))
        index = rng.randrange(8)
        msg.data[index] ^= rng.randrange(1, 256)
        with pytest.raises(protocol.CrcError):
            protocol.decode(msg)


def test_valid_frames_with_random_ids_of_ours_decode() -> None:
    rng = random.Random(11)
    for _ in range(5000):
        frame = random_valid_frame(rng)
        assert protocol.decode(protocol.encode(frame)) is not None


@pytest.mark.parametrize(
    "thing",
    [None, 0, "x", object(), can.Message(arbitration_id=0x200, is_extended_id=False, data=None)],
)
def test_garbage_objects_raise_protocol_error(thing: object) -> None:
    with pytest.raises(protocol.ProtocolError):
        protocol.decode(thing)  # type: ignore[arg-type]
    with pytest.raises(protocol.ProtocolError):
        protocol.Receiver().accept(thing)  # type: ignore[arg-type]


def test_out_of_range_raw_values_are_rejected() -> None:
    msg = protocol.encode(protocol.TorqueCommand(1, protocol.Mode.ENABLE, 0.0, 0.0, 1))
    data = bytearray(msg.data)
    data[1] = (data[1] & 0x0F) | (3 << 4)  # mode 3: reserved
    msg.data = _with_crc(data, "DSP_TorqueCmd")
    with pytest.raises(protocol.RangeError):
        protocol.decode(msg)
    data = bytearray(msg.data)
    data[1] = (data[1] & 0x0F) | (1 << 4)
    data[2:4] = (32501).to_bytes(2, "little")  # 65002 N·m > 65000
    msg.data = _with_crc(data, "DSP_TorqueCmd")
    with pytest.raises(protocol.RangeError) as info:
        protocol.decode(msg)
    assert info.value.reason == "out_of_range"


def test_rates_counter_must_match_tick() -> None:
    msg = protocol.encode(protocol.MeasurementRates(0x123, 0.0, 0.0))
    data = bytearray(msg.data)
    data[1] = (data[1] & 0xF0) | 0x4
    msg.data = _with_crc(data, "PLANT_Rates")
    with pytest.raises(protocol.RangeError):
        protocol.decode(msg)


def _with_crc(data: bytearray, name: str) -> bytearray:
    from protocol import e2e

    data[0] = e2e.profile2_crc(data, protocol.layouts()[name].data_ids)
    return data


def test_reason_strings_are_stable() -> None:
    assert {
        cls.__name__: cls.reason
        for cls in (
            protocol.UnknownIdError, protocol.DlcError, protocol.CrcError, protocol.RangeError,
            protocol.FrameTypeError, protocol.CounterJumpError, protocol.CounterRepeatError,
            protocol.NonFiniteError, protocol.EncodeRangeError, protocol.EncodeError,
            protocol.DecodeError,
        )
    } == {
        "UnknownIdError": "unknown_id",
        "DlcError": "wrong_dlc",
        "CrcError": "bad_crc",
        "RangeError": "out_of_range",
        "FrameTypeError": "remote_or_error_frame",
        "CounterJumpError": "counter_jump",
        "CounterRepeatError": "counter_repeat",
        "NonFiniteError": "non_finite",
        "EncodeRangeError": "encode_out_of_range",
        "EncodeError": "encode_invalid",
        "DecodeError": "malformed",
    }
