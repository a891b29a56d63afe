"""E2E Profile 2: CRC-8H2F check value and agreement with cantools.autosar.end_to_end."""

from __future__ import annotations

import random

import cantools
import pytest
from cantools.autosar.end_to_end import compute_profile2_crc
from cantools.database.can.formats.arxml.end_to_end_properties import (
    AutosarEnd2EndProperties,
)
from cantools.database.can.formats.arxml.message_specifics import AutosarMessageSpecifics
from cantools.database.can.message import Message

import protocol
from protocol import e2e


def test_crc8h2f_check_value() -> None:
    assert e2e.crc8h2f(b"123456789") == 0xDF == e2e.CRC8H2F_CHECK


def test_table16_matches_byte_table() -> None:
    rng = random.Random(1)
    for _ in range(2000):
        word, crc = rng.randrange(1 << 16), rng.randrange(256)
        assert e2e.TABLE16[word ^ crc] == e2e.TABLE[e2e.TABLE[crc ^ (word & 0xFF)] ^ (word >> 8)]


def test_profile2_matches_cantools_with_a_data_id() -> None:
    rng = random.Random(2)
    for _ in range(5000):
        payload = bytes(rng.randrange(256) for _ in range(8))
        ids = [rng.randrange(256) for _ in range(16)]
        assert e2e.profile2_crc(payload, ids) == compute_profile2_crc(payload, ids[payload[1] & 15])


@pytest.mark.parametrize("name", list(protocol.layouts()))
def test_every_frame_crc_matches_cantools_message_form(name: str) -> None:
    """cantools' Message form (DataIDList from the message's autosar.e2e) agrees too."""
    layout = protocol.layouts()[name]
    msg: Message = cantools.database.load_file(protocol.dbc_path()).get_message_by_name(name)
    e2e_props = AutosarEnd2EndProperties()
    e2e_props.data_ids = list(layout.data_ids)
    e2e_props.payload_length = 8
    msg.autosar = AutosarMessageSpecifics()
    msg.autosar.e2e = e2e_props
    rng = random.Random(3)
    for counter in range(16):
        payload = bytearray(rng.randrange(256) for _ in range(8))
        payload[1] = (payload[1] & 0xF0) | counter
        expected = e2e.profile2_crc(payload, layout.data_ids)
        assert compute_profile2_crc(bytes(payload), msg) == expected


def test_data_ids_are_distinct_across_messages() -> None:
    every = [d for layout in protocol.layouts().values() for d in layout.data_ids]
    assert len(every) == len(set(every)) == 16 * len(protocol.layouts())


def test_wire_crc_is_profile2(db) -> None:
    frame = protocol.MeasurementRates(1234, 0.25, -0.125)
    data = bytes(protocol.encode(frame).data)
    ids = protocol.layouts()["PLANT_Rates"].data_ids
    assert data[0] == compute_profile2_crc(data, ids[data[1] & 15])
