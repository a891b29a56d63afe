"""Receiver: alive-counter repeat / jump / resync, tick unwrapping across wrap-around."""

from __future__ import annotations

import pytest

import protocol
from protocol import Mode


def cmd(counter: int, tick_echo: int = 0) -> protocol.TorqueCommand:
    return protocol.TorqueCommand(tick_echo, Mode.ENABLE, 0.0, 0.0, counter)


def test_first_frame_accepted_then_sequence() -> None:
    rx = protocol.Receiver()
    for i in range(40):
        rx.accept(protocol.encode(cmd((i + 5) % 16, i)))


def test_repeat_is_rejected() -> None:
    rx = protocol.Receiver()
    rx.accept(protocol.encode(cmd(3)))
    with pytest.raises(protocol.CounterRepeatError) as info:
        rx.accept(protocol.encode(cmd(3)))
    assert info.value.reason == "counter_repeat"
    rx.accept(protocol.encode(cmd(4)))


def test_jump_is_rejected_then_resyncs_on_the_next_frame() -> None:
    rx = protocol.Receiver()
    rx.accept(protocol.encode(cmd(3)))
    with pytest.raises(protocol.CounterJumpError) as info:
        rx.accept(protocol.encode(cmd(6)))
    assert info.value.reason == "counter_jump"
    assert rx.accept(protocol.encode(cmd(7))).counter == 7


def test_counter_wraps_15_to_0() -> None:
    rx = protocol.Receiver()
    rx.accept(protocol.encode(cmd(15)))
    rx.accept(protocol.encode(cmd(0)))


def test_max_delta_counter_tolerates_lost_frames() -> None:
    rx = protocol.Receiver(max_delta_counter=2)
    rx.accept(protocol.encode(cmd(1)))
    rx.accept(protocol.encode(cmd(3)))
    with pytest.raises(protocol.CounterJumpError):
        rx.accept(protocol.encode(cmd(6)))
    with pytest.raises(ValueError):
        protocol.Receiver(max_delta_counter=0)


def test_counters_are_per_message() -> None:
    rx = protocol.Receiver()
    rx.accept(protocol.encode(protocol.MeasurementAngles(10, 0.0, 0.0)))
    rx.accept(protocol.encode(protocol.MeasurementRates(10, 0.0, 0.0)))
    rx.accept(protocol.encode(protocol.MeasurementAngles(11, 0.0, 0.0)))
    rx.accept(protocol.encode(protocol.MeasurementRates(11, 0.0, 0.0)))


def test_bad_crc_leaves_the_state_untouched() -> None:
    rx = protocol.Receiver(max_delta_counter=2)
    rx.accept(protocol.encode(cmd(1, 100)))
    bad = protocol.encode(cmd(2, 101))
    bad.data[3] ^= 0x40
    with pytest.raises(protocol.CrcError):
        rx.accept(bad)
    assert rx.tick_ref == 100
    rx.accept(protocol.encode(cmd(3, 102)))


@pytest.mark.parametrize("start", [0, 200, 4000, 65000, 1_000_000])
def test_ticks_unwrap_across_every_wrap(start: int) -> None:
    # A 7-tick stride (counter delta 7) walks every wrap of the 8/12/16-bit ticks quickly.
    rx = protocol.Receiver(max_delta_counter=14, tick_ref=start if start else None)
    for tick in range(start, start + 70_000, 7 if start else 1):
        angles = rx.accept(protocol.encode(protocol.MeasurementAngles(tick, 0.0, 0.0)))
        rates = rx.accept(protocol.encode(protocol.MeasurementRates(tick, 0.0, 0.0)))
        assert angles.tick == rates.tick == tick
        if start == 0 and tick > 3000:
            break


def test_command_tick_echo_unwraps_past_16_bits() -> None:
    rx = protocol.Receiver(tick_ref=65_530)
    for i, tick in enumerate(range(65_530, 65_600)):
        frame = rx.accept(protocol.encode(cmd(i % 16, tick)))
        assert frame.tick_echo == tick
        assert frame.counter == i % 16


def test_angles_tick_survives_a_long_outage() -> None:
    rx = protocol.Receiver(max_delta_counter=14, tick_ref=990)
    assert rx.accept(protocol.encode(protocol.MeasurementAngles(1000, 0.0, 0.0))).tick == 1000
    # 100 ticks lost: a 4-bit tick could not tell, the 8-bit one can.
    frame = rx.accept(protocol.encode(protocol.MeasurementAngles(1101, 0.0, 0.0)))
    assert frame.tick == 1101


def test_status_ticks_and_observe_tick() -> None:
    rx = protocol.Receiver()
    rx.observe_tick(200_000)
    status = protocol.Status(protocol.Node.DSP, protocol.State.RUNNING, protocol.FaultFlags(0),
                             200_010, 4)
    assert rx.accept(protocol.encode(status)) == status
    rx.reset()
    assert rx.tick_ref is None
    assert rx.accept(protocol.encode(status)).tick == 200_010 & 0xFFFF


def test_unwrap_never_goes_negative() -> None:
    rx = protocol.Receiver(tick_ref=2)
    assert rx.unwrap(0xFF, 8) == 0xFF
