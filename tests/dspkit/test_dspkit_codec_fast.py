"""The fast tier's share of test_dspkit_codec.py: the same four tests of the C codec
against the Python one (encode and decode both ways, Python's encodings decoded in C,
corrupted frames rejected alike, one receiver stream), on 10 000 random frames per message
(the stream 50 000) instead of 100 000 (500 000): the slow tier runs those."""

from __future__ import annotations

import pytest

from hil.dspkit import native
from tests.dspkit import test_dspkit_codec as full

FAST_N = 10_000


@pytest.fixture(autouse=True)
def fewer_frames(monkeypatch: pytest.MonkeyPatch) -> None:
    assert FAST_N < full.N
    monkeypatch.setattr(full, "N", FAST_N)


@pytest.mark.parametrize("name", full.MESSAGES)
def test_encode_and_decode_both_ways_on_fewer_frames(kit: native.Native, name: str) -> None:
    full.test_encode_both_ways_and_decode_both_ways(kit, name)


@pytest.mark.parametrize("name", full.MESSAGES)
def test_python_encodings_decode_in_c_on_fewer_frames(kit: native.Native, name: str) -> None:
    full.test_every_python_encoding_decodes_in_c(kit, name)


@pytest.mark.parametrize("name", full.MESSAGES)
def test_corrupted_frames_rejected_alike_on_fewer_frames(kit: native.Native, name: str) -> None:
    full.test_corrupted_frames_rejected_alike(kit, name)


def test_receiver_stream_same_reasons_and_ticks_on_fewer_frames(kit: native.Native) -> None:
    full.test_receiver_stream_same_reasons_and_ticks(kit)
