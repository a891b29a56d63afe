"""The fast tier's share of test_protocol_codec.py's byte identity with cantools.

The two properties there (encode byte-identical to cantools' encoding, decode equal to
cantools' decoding) run 2000 frames each in the slow tier; here the same test bodies run
on 200 frames each (hypothesis' ``inner_test``: the body under ``@given``).
"""

from __future__ import annotations

import test_protocol_codec as full
from hypothesis import given, settings
from strategies import frames

import protocol

FAST_EXAMPLES = 200


@settings(max_examples=FAST_EXAMPLES, deadline=None)
@given(frames)
def test_encode_is_byte_identical_to_cantools_on_fewer_frames(db, frame: protocol.Frame) -> None:
    full.test_encode_is_byte_identical_to_cantools.hypothesis.inner_test(db, frame)


@settings(max_examples=FAST_EXAMPLES, deadline=None)
@given(frames)
def test_decode_matches_cantools_on_fewer_frames(db, frame: protocol.Frame) -> None:
    full.test_decode_matches_cantools.hypothesis.inner_test(db, frame)
