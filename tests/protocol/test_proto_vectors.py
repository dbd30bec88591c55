"""Every byte vector of docs/protocol.md §6 (and §4.4), encode and decode."""

from __future__ import annotations

import pytest

from p2dx.protocol import Cmd, Framer, checksum, encode_command, parse_command
from p2dx.protocol.commands import encode_digout, encode_vel2
from p2dx.protocol.sip import (
    Encoder,
    Identity,
    Sip,
    SyncEcho,
    decode_packet,
    encode_encoder,
    encode_identity,
    encode_sip,
)
from tests.protocol.proto_helpers import (
    ENCODER_44,
    SIP_A,
    SIP_B,
    SYNC2_MOBILESIM_P2DE,
    SYNC2_ROBOT_P2DX,
    h,
)


def one_packet(wire: bytes):
    f = Framer()
    pkts = f.feed(wire)
    assert len(pkts) == 1, f.stats
    assert f.stats.garbage_bytes == 0
    assert f.pending == 0
    assert pkts[0].to_bytes() == wire
    return pkts[0]


# (encoder call, document bytes, expected (cmd, arg_type, value) after parse)
COMMANDS = [
    # 6.1 handshake and plain commands
    (lambda: encode_command(Cmd.PULSE), "FA FB 03 00 00 00", (0, None, None)),
    (lambda: encode_command(Cmd.OPEN), "FA FB 03 01 00 01", (1, None, None)),
    (lambda: encode_command(Cmd.CLOSE), "FA FB 03 02 00 02", (2, None, None)),
    (lambda: encode_command(Cmd.OPEN, 1), "FA FB 06 01 3B 01 00 02 3B", (1, 0x3B, 1)),
    (lambda: encode_command(Cmd.CLOSE, 1), "FA FB 06 02 3B 01 00 03 3B", (2, 0x3B, 1)),
    (lambda: encode_command(Cmd.ENABLE, 1), "FA FB 06 04 3B 01 00 05 3B", (4, 0x3B, 1)),
    (lambda: encode_command(Cmd.ENABLE, 0), "FA FB 06 04 3B 00 00 04 3B", (4, 0x3B, 0)),
    (lambda: encode_command(Cmd.CONFIG, 1), "FA FB 06 12 3B 01 00 13 3B", (18, 0x3B, 1)),
    (lambda: encode_command(Cmd.HOSTBAUD, 2), "FA FB 06 32 3B 02 00 34 3B", (50, 0x3B, 2)),
    (lambda: encode_command(Cmd.ENCODER, 2), "FA FB 06 13 3B 02 00 15 3B", (19, 0x3B, 2)),
    (lambda: encode_command(Cmd.IOREQUEST, 2), "FA FB 06 28 3B 02 00 2A 3B", (40, 0x3B, 2)),
    (lambda: encode_command(Cmd.SONAR, 0), "FA FB 06 1C 3B 00 00 1C 3B", (28, 0x3B, 0)),
    (lambda: encode_command(Cmd.STOP), "FA FB 03 1D 00 1D", (29, None, None)),
    (lambda: encode_command(Cmd.ESTOP), "FA FB 03 37 00 37", (55, None, None)),
    # 6.2 motion commands
    (lambda: encode_command(Cmd.VEL, 300), "FA FB 06 0B 3B 2C 01 37 3C", (11, 0x3B, 300)),
    (lambda: encode_command(Cmd.VEL, -300), "FA FB 06 0B 1B 2C 01 37 1C", (11, 0x1B, -300)),
    (lambda: encode_command(Cmd.RVEL, -20), "FA FB 06 15 1B 14 00 29 1B", (21, 0x1B, -20)),
    (lambda: encode_command(Cmd.RVEL, 20), "FA FB 06 15 3B 14 00 29 3B", (21, 0x3B, 20)),
    (lambda: encode_command(Cmd.SETV, 500), "FA FB 06 06 3B F4 01 FA 3C", (6, 0x3B, 500)),
    (lambda: encode_command(Cmd.SETA, -300), "FA FB 06 05 1B 2C 01 31 1C", (5, 0x1B, -300)),
    (lambda: encode_command(Cmd.HEAD, -90), "FA FB 06 0C 1B 5A 00 66 1B", (12, 0x1B, -90)),
    (lambda: encode_vel2(10, 10), "FA FB 06 20 3B 0A 0A 2A 45", (32, 0x3B, 0x0A0A)),
    (lambda: encode_vel2(-10, 10, aria_form=True), "FA FB 06 20 1B F6 09 16 24",
     (32, 0x1B, -0x09F6)),
    (lambda: encode_digout(0xFF, 0x01, aria_form=True), "FA FB 06 1E 1B FF 00 1D 1B",
     (30, 0x1B, -0x00FF)),
]


@pytest.mark.parametrize(("make", "doc", "parsed"), COMMANDS, ids=[c[1] for c in COMMANDS])
def test_command_vectors_encode_and_parse(make, doc, parsed):
    wire = h(doc)
    assert make() == wire
    c = parse_command(one_packet(wire))
    assert (c.cmd, c.arg_type, c.value) == parsed
    assert c.problem is None
    assert c.extra == b""


def test_vel2_and_digout_halves_parse_back():
    left, right = parse_command(one_packet(h("FA FB 06 20 1B F6 09 16 24"))).high_low
    assert (left, right) == (-10, 10)
    assert parse_command(one_packet(h("FA FB 06 20 3B 0A 0A 2A 45"))).high_low == (10, 10)
    # DIGOUT: high byte = mask 0xFF, low byte = value 0x01
    assert parse_command(one_packet(h("FA FB 06 1E 1B FF 00 1D 1B"))).raw16 == 0xFF01


def test_checksum_worked_examples_of_1_2():
    assert checksum(h("0B 3B 2C 01")) == 0x373C
    assert checksum(h("01")) == 0x0001
    assert checksum(h("20 1B F6 09")) == 0x1624  # modulo wrap
    assert checksum(h("0F 2B 04 01 06 02 45")) == 0x196B  # odd: XOR of the last byte


def test_string_vectors_6_3():
    say = h("FA FB 09 0F 2B 04 01 06 02 45 19 6B")
    assert encode_command(Cmd.SAY, bytes([1, 6, 2, 0x45])) == say
    c = parse_command(one_packet(say))
    assert (c.cmd, c.arg_type, c.data, c.extra) == (15, 0x2B, h("01 06 02 45"), b"")
    hi = h("FA FB 08 EE 2B 02 68 69 00 59 93")
    assert encode_command(Cmd.SIM_MESSAGE, "hi") == hi
    c = parse_command(one_packet(hi))
    assert (c.data, c.extra) == (b"hi", b"\x00")  # comStr: prefix counts 2, NUL also sent


@pytest.mark.parametrize(
    ("wire", "ident"),
    [
        (SYNC2_MOBILESIM_P2DE, ("MobileSim", "Pioneer", "p2de")),
        (SYNC2_ROBOT_P2DX, ("ROBOT", "Pioneer", "p2dx")),
    ],
)
def test_sync2_replies(wire, ident):
    assert encode_identity(*ident) == wire
    msg = decode_packet(one_packet(wire))
    assert msg == Identity(*ident)


@pytest.mark.parametrize("n", [0, 1, 2])
def test_sync_echoes(n):
    wire = [h("FA FB 03 00 00 00"), h("FA FB 03 01 00 01"), h("FA FB 03 02 00 02")][n]
    assert decode_packet(one_packet(wire)) == SyncEcho(n)


def test_encoder_vector_4_4():
    assert encode_encoder(123456, -42) == ENCODER_44
    assert decode_packet(one_packet(ENCODER_44)) == Encoder(123456, -42)


SIP_A_FIELDS = Sip(
    0x32, 1000, 500, 1024, 100, 120, 125, 0x0000, 0, 0x001F, 0, ((0, 1000), (7, 5000)),
    0, 5, 128, 0xFF, 0x00,
)
SIP_B_FIELDS = Sip(
    0x33, 0x7FF0, 16, -512, -50, 50, 130, 0x0101, 0, 0x0001, 0, (),
    0, 0, 0, 0xFF, 0xFF, 130, 0, -100, 0,
)


@pytest.mark.parametrize(("wire", "fields"), [(SIP_A, SIP_A_FIELDS), (SIP_B, SIP_B_FIELDS)],
                         ids=["A", "B"])
def test_sip_vectors_6_4(wire, fields):
    msg = decode_packet(one_packet(wire))
    assert msg == fields  # every listed field, nothing left over (extra b"", problem None)
    assert encode_sip(fields) == wire
    assert len(one_packet(wire).payload) == (31 if fields.type == 0x32 else 32) - 1
