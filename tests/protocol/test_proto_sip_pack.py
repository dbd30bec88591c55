"""``pack_sip`` (the mock's fast SIP encoder) writes exactly what ``encode_sip`` writes and
``decode_sip`` reads back: one layout for both directions."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from p2dx.protocol.framer import Framer
from p2dx.protocol.sip import SIP_TRAILING_FIELDS, Sip, decode_sip, encode_sip, pack_sip

U8, U16 = st.integers(0, 0xFF), st.integers(0, 0xFFFF)
I16 = st.integers(-0x8000, 0x7FFF)
_TRAIL = {"<H": U16, "<B": U8, "<h": I16, "<b": st.integers(-128, 127),
          "<I": st.integers(0, 2**32 - 1)}


@st.composite
def sips(draw):
    head = (draw(st.sampled_from((0x32, 0x33))), draw(U16), draw(U16), draw(I16), draw(I16),
            draw(I16), draw(U8), draw(U16), draw(I16), draw(U16), draw(U8))
    sonar = tuple(draw(st.lists(st.tuples(U8, U16), max_size=32)))
    tail = tuple(draw(U8) for _ in range(5))
    k = draw(st.integers(0, len(SIP_TRAILING_FIELDS)))
    trailing = tuple(draw(_TRAIL[fmt]) for _, fmt in SIP_TRAILING_FIELDS[:k])
    return head, sonar, tail, trailing


@pytest.mark.slow
@settings(max_examples=300, deadline=None)
@given(sips())
def test_pack_sip_equals_encode_sip_and_decodes_back(parts):
    head, sonar, tail, trailing = parts
    sip = Sip(*head, sonar, *tail, *trailing)
    wire = pack_sip(head, sonar, tail, trailing)
    assert wire == encode_sip(sip)
    (pkt,) = Framer().feed(wire, 0.0)
    assert decode_sip(pkt) == sip


def test_pack_sip_refuses_a_value_that_does_not_fit():
    head = (0x32, 70000, 0, 0, 0, 0, 0, 0, 0, 0, 0)  # XPOS is 16 bits
    with pytest.raises(ValueError, match="out of range"):
        pack_sip(head, (), (0, 0, 0, 0, 0))
