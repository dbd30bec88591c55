"""Property tests (hypothesis): round trips, never raising, recovery, bit flips."""

from __future__ import annotations

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from p2dx.convert import SipConverter
from p2dx.params import model_params
from p2dx.protocol import Framer, encode_command, parse_command
from p2dx.protocol.commands import (
    ArgKind,
    Cmd,
    arg_kind,
    arg_range,
    encode_digout,
    encode_vel2,
)
from p2dx.protocol.sip import (
    CONFIG_FIELDS,
    SIP_TRAILING_FIELDS,
    Config,
    Sip,
    decode_packet,
    encode_config,
    encode_sip,
)

FAST = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def frame_one(wire: bytes, garbage: bytes = b""):
    f = Framer()
    pkts = f.feed(garbage + wire)
    assert len(pkts) == 1
    assert pkts[0].to_bytes() == wire
    return pkts[0]


def _range(cmd: int, kind: ArgKind) -> tuple[int, int]:
    return arg_range(cmd)


KINDS = {c: arg_kind(c) for c in Cmd if c != Cmd.SIM_SET_POSE}
"""Every command with a generic argument form (SIM_SET_POSE has its own encoder)."""
INT_CMDS = [c for c, k in KINDS.items() if k in (ArgKind.UINT, ArgKind.SINT, ArgKind.OPT_INT)]
STR_CMDS = [c for c, k in KINDS.items() if k is ArgKind.STR]


@st.composite
def int_commands(draw):
    cmd = draw(st.sampled_from(INT_CMDS))
    lo, hi = _range(cmd, KINDS[cmd])
    return cmd, draw(st.integers(lo, hi))


@FAST
@given(int_commands())
def test_int_commands_round_trip(cv):
    cmd, value = cv
    c = parse_command(frame_one(encode_command(cmd, value)))
    assert (c.cmd, c.value, c.problem, c.extra) == (cmd, value, None, b"")


@FAST
@given(st.sampled_from(STR_CMDS), st.binary(max_size=199), st.booleans())
def test_string_commands_round_trip(cmd, data, as_text):
    if as_text:
        text = data.decode("latin-1").encode("ascii", "replace").decode()
        c = parse_command(frame_one(encode_command(cmd, text)))
        assert (c.data, c.extra) == (text.encode(), b"\x00")
    else:
        c = parse_command(frame_one(encode_command(cmd, data)))
        assert (c.data, c.extra, c.problem) == (data, b"", None)


@FAST
@given(st.integers(-127, 127), st.integers(-127, 127), st.booleans())
def test_vel2_round_trip_both_forms(left, right, aria):
    c = parse_command(frame_one(encode_vel2(left, right, aria_form=aria)))
    assert c.cmd == Cmd.VEL2
    assert c.high_low == (left, right)


@FAST
@given(st.integers(0, 255), st.integers(0, 255), st.booleans())
def test_digout_round_trip(mask, value, aria):
    c = parse_command(frame_one(encode_digout(mask, value, aria_form=aria)))
    assert c.raw16 == (mask << 8) | value


def test_bare_commands_round_trip():
    for cmd, kind in KINDS.items():
        if kind in (ArgKind.NONE, ArgKind.OPT_INT):
            c = parse_command(frame_one(encode_command(cmd)))
            assert (c.cmd, c.arg_type, c.value) == (cmd, None, None)


_FMT_RANGES = {"<B": (0, 255), "<b": (-128, 127), "<H": (0, 65535), "<h": (-32768, 32767),
               "<I": (0, 2**32 - 1), "<i": (-(2**31), 2**31 - 1)}


@st.composite
def sips(draw):
    u16, s16, u8 = st.integers(0, 65535), st.integers(-32768, 32767), st.integers(0, 255)
    sonar = draw(st.lists(st.tuples(st.integers(0, 31), u16), max_size=32))
    n_trailing = draw(st.integers(-1, len(SIP_TRAILING_FIELDS)))  # -1: P2OS, ends at DIGOUT
    head = [draw(x) for x in (u16, u16, s16, s16, s16, u8, u16, s16, u16, u8)]
    tail = [draw(u8) for _ in range(5)]
    trailing = [draw(st.integers(*_FMT_RANGES[f])) for _, f in SIP_TRAILING_FIELDS]
    trailing = [v if i < n_trailing else None for i, v in enumerate(trailing)]
    return Sip(draw(st.sampled_from([0x32, 0x33])), *head, tuple(sonar), *tail, *trailing)


@FAST
@given(sips(), st.binary(max_size=20))
def test_random_sips_round_trip_and_convert(sip, garbage):
    wire = encode_sip(sip)
    msg = decode_packet(frame_one(wire, garbage.replace(b"\xfa", b"")))
    assert msg == sip
    state = SipConverter(model_params("p2dx")).update(msg, 0.0)
    assert len(state.sonar_range) == 16


@st.composite
def configs(draw):
    n = draw(st.integers(0, len(CONFIG_FIELDS)))
    vals = {}
    for name, kind in CONFIG_FIELDS[:n]:
        if kind == "str":
            vals[name] = draw(st.text(st.characters(min_codepoint=1, max_codepoint=255),
                                      max_size=12))
        else:
            vals[name] = draw(st.integers(*_FMT_RANGES[kind]))
    return Config(**vals, fields_present=n)


@FAST
@given(configs())
def test_random_configs_round_trip(cfg):
    assert decode_packet(frame_one(encode_config(cfg))) == cfg


@settings(max_examples=300, deadline=None)
@given(st.binary(max_size=600), st.lists(st.integers(0, 600), max_size=8))
def test_any_byte_stream_never_raises(data, cuts):
    f = Framer(stale_after_s=0.05)
    conv = SipConverter(model_params("p2dx"))
    bounds = sorted({0, len(data), *[c % (len(data) + 1) for c in cuts]})
    pkts = []
    for k, (a, b) in enumerate(zip(bounds, bounds[1:], strict=False)):
        pkts += f.feed(data[a:b], now=k * 0.03)
    pkts += f.finish()
    for p in pkts:
        msg = decode_packet(p)
        parse_command(p)
        if isinstance(msg, Sip):
            conv.update(msg, 0.0)
    s = f.stats
    assert s.bytes_in == len(data) == sum(len(p.to_bytes()) for p in pkts) + s.garbage_bytes


PACKETS = [encode_command(Cmd.VEL, -300), encode_command(Cmd.CLOSE, 1),
           encode_sip(Sip(0x32, 1, 2, 3, 4, 5, 125, 0, 0, 1, 0, ((1, 500),), 0, 5, 0, 0, 0))]


@settings(max_examples=200, deadline=None)
@given(st.binary(max_size=60), st.sampled_from(PACKETS))
def test_valid_packet_after_garbage_is_recovered_at_every_split(garbage, wire):
    stream = garbage + wire
    for cut in range(len(stream) + 1):
        f = Framer()
        pkts = f.feed(stream[:cut]) + f.feed(stream[cut:]) + f.finish()
        assert pkts, cut
        assert pkts[-1].to_bytes() == wire, cut
        assert pkts[-1].offset == len(garbage)


@settings(max_examples=100, deadline=None)
@given(st.sampled_from(PACKETS + [encode_sip(Sip(0x33, *range(10), ((0, 1),), 1, 2, 3, 4, 5))]),
       st.data())
def test_single_bit_flip_is_detected(wire, data):
    bit = data.draw(st.integers(0, len(wire) * 8 - 1))
    bad = bytearray(wire)
    bad[bit // 8] ^= 1 << (bit % 8)
    f = Framer()
    pkts = f.feed(bytes(bad)) + f.finish()
    assert all(p.offset != 0 for p in pkts)  # never a (different) valid packet at that offset
    assert f.stats.packets == len(pkts)


def test_every_single_bit_flip_of_the_doc_sips():
    from tests.protocol.proto_helpers import SIP_A, SIP_B

    for wire in (SIP_A, SIP_B):
        for bit in range(len(wire) * 8):
            bad = bytearray(wire)
            bad[bit // 8] ^= 1 << (bit % 8)
            f = Framer()
            assert not any(p.offset == 0 for p in f.feed(bytes(bad)) + f.finish()), bit
