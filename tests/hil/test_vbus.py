"""hil.bus.lean_virtual.LeanVirtualBus: python-can's virtual bus, a field-by-field copy per frame.

What a receiver gets must be what python-can's own VirtualBus would have given it."""

from __future__ import annotations

import itertools

import can
import pytest
from can.interfaces.virtual import VirtualBus

from hil.bus.lean_virtual import LeanVirtualBus
from hil.bus.open import open_bus
from hil.config.bus_profile import load_bus_profile

FIELDS = ("arbitration_id", "is_extended_id", "is_remote_frame", "is_error_frame", "channel",
          "dlc", "data", "is_fd", "is_rx", "bitrate_switch", "error_state_indicator",
          "timestamp")

MESSAGES = [
    can.Message(arbitration_id=0x200, data=bytes(range(8)), is_extended_id=False,
                timestamp=12.5),
    can.Message(arbitration_id=0x1ABCDEF, data=b"\x01\x02", is_extended_id=True),
    can.Message(arbitration_id=0x7FF, is_remote_frame=True, dlc=4, is_extended_id=False),
    can.Message(arbitration_id=0x123, data=bytes(64), is_fd=True, bitrate_switch=True,
                error_state_indicator=True, is_extended_id=False),
    can.Message(is_error_frame=True),
]


def _deliver(cls, msg, channel, own=False):
    tx = cls(channel=channel, preserve_timestamps=True, receive_own_messages=own)
    rx = cls(channel=channel)
    try:
        tx.send(msg)
        got = rx.recv(0.5)
        echo = tx.recv(0.0) if own else None
    finally:
        tx.shutdown()
        rx.shutdown()
    return got, echo


@pytest.mark.parametrize("msg", MESSAGES)
def test_same_message_as_python_cans_virtual_bus(msg):
    ours, _ = _deliver(LeanVirtualBus, msg, "lean-eq")
    theirs, _ = _deliver(VirtualBus, msg, "plain-eq")
    for name in FIELDS:
        a, b = getattr(ours, name), getattr(theirs, name)
        if name == "channel":
            assert (a, b) == ("lean-eq", "plain-eq")
        else:
            assert a == b, name


def test_own_echo_is_marked_tx_and_copies_are_independent():
    msg = can.Message(arbitration_id=0x100, data=bytearray(b"\x00" * 8), is_extended_id=False)
    got, echo = _deliver(LeanVirtualBus, msg, "lean-own", own=True)
    assert got.is_rx and not echo.is_rx
    got.data[0] = 0xFF
    assert msg.data[0] == 0 and echo.data[0] == 0  # each receiver has its own bytes


@pytest.mark.parametrize("tx_cls,rx_cls", list(itertools.permutations(
    [LeanVirtualBus, VirtualBus])))
def test_interoperates_with_plain_virtual_buses_on_one_channel(tx_cls, rx_cls):
    tx, rx = tx_cls(channel="mixed"), rx_cls(channel="mixed")
    try:
        tx.send(MESSAGES[0])
        assert bytes(rx.recv(0.5).data) == bytes(MESSAGES[0].data)
    finally:
        tx.shutdown()
        rx.shutdown()


def test_full_queue_raises_like_python_can():
    tx = LeanVirtualBus(channel="full")
    rx = LeanVirtualBus(channel="full", rx_queue_size=1)
    try:
        tx.send(MESSAGES[0])
        with pytest.raises(can.CanOperationError):
            tx.send(MESSAGES[0], timeout=0.01)
    finally:
        tx.shutdown()
        rx.shutdown()


def test_the_virtual_profile_opens_it():
    bus = open_bus(load_bus_profile("virtual"), "profile-check")
    try:
        assert isinstance(bus, LeanVirtualBus)
    finally:
        bus.shutdown()


def test_echo_suppression_drops_late_echoes_and_keeps_peer_frames():
    """udp_multicast hands a node its own frames back; after a stall they come late."""
    from hil.bus.echo import ECHO_MEMORY, EchoSuppressingBus

    inner = LeanVirtualBus(channel="echo", receive_own_messages=True)
    peer = LeanVirtualBus(channel="echo")
    node = EchoSuppressingBus(inner)
    try:
        n = 3000  # 1 s at 1 kHz: all echoes read only after all were sent (a long stall)
        assert n < ECHO_MEMORY
        for k in range(n):
            node.send(can.Message(arbitration_id=0x200, data=k.to_bytes(8, "little"),
                                  is_extended_id=False))
        assert all(node.recv(0.0) is None for _ in range(n))
        assert node.echoes_dropped == n
        # a peer's frame gets through, also one with the same bytes on its own ID
        peer.send(can.Message(arbitration_id=0x100, data=(5).to_bytes(8, "little"),
                              is_extended_id=False))
        got = node.recv(0.5)
        assert got is not None and got.arbitration_id == 0x100
    finally:
        node.shutdown()
        peer.shutdown()
