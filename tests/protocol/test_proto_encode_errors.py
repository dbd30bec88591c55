"""Values that cannot be encoded raise ValueError naming the command and the range."""

from __future__ import annotations

import pytest

from p2dx.protocol import Cmd, encode_command
from p2dx.protocol.commands import encode_digout, encode_ptupos, encode_vel2


@pytest.mark.parametrize(
    ("call", "words"),
    [
        (lambda: encode_command(Cmd.VEL, 40000), ["VEL", "40000", "-32767..32767"]),
        (lambda: encode_command(Cmd.VEL, -32768), ["VEL", "-32767..32767"]),
        (lambda: encode_vel2(128, 0), ["VEL2", "left", "128", "-127..127"]),
        (lambda: encode_vel2(0, -128), ["VEL2", "right", "-128", "-127..127"]),
        (lambda: encode_command(Cmd.HOSTBAUD, 5), ["HOSTBAUD", "5", "0..4"]),
        (lambda: encode_command(Cmd.SETV, -1), ["SETV", "0..32767"]),
        (lambda: encode_command(Cmd.ENABLE, 2), ["ENABLE", "0..1"]),
        (lambda: encode_command(Cmd.SAY, bytes(200)), ["SAY", "200", "199"]),
        (lambda: encode_command(Cmd.SIM_MESSAGE, "x" * 200), ["SIM_MESSAGE", "200", "199"]),
        (lambda: encode_command(Cmd.VEL), ["VEL", "needs an argument"]),
        (lambda: encode_command(Cmd.VEL, "fast"), ["VEL", "not a string"]),
        (lambda: encode_command(Cmd.VEL2, 5), ["VEL2", "encode_vel2"]),
        (lambda: encode_digout(256, 0), ["DIGOUT", "mask", "0..255"]),
        (lambda: encode_ptupos(5, 0), ["PTUPOS", "1..4"]),
        (lambda: encode_command(256), ["0..255"]),
        (lambda: encode_command(Cmd.SIM_SET_POSE, 3), ["SIM_SET_POSE", "encode_sim_set_pose"]),
        (lambda: encode_command(Cmd.SIM_SET_POSE), ["SIM_SET_POSE", "encode_sim_set_pose"]),
    ],
)
def test_encode_error_names_command_and_range(call, words):
    with pytest.raises(ValueError) as exc:  # noqa: PT011 - the message is checked below
        call()
    for w in words:
        assert w in str(exc.value)


def test_limits_themselves_encode():
    assert encode_command(Cmd.VEL, 32767)[4:7] == bytes([0x3B, 0xFF, 0x7F])
    assert encode_command(Cmd.VEL, -32767)[4:7] == bytes([0x1B, 0xFF, 0x7F])
    assert len(encode_command(Cmd.SAY, bytes(199))) == 3 + 1 + 2 + 199 + 2
    assert encode_vel2(-127, 127, aria_form=True)[4] == 0x1B
    assert encode_command(110, -5)[4] == 0x1B  # numbers not in the table: any short


def test_sim_set_pose_has_its_own_encoder():
    from p2dx.protocol.commands import encode_sim_set_pose

    pkt = encode_sim_set_pose(1000, -2000, 90)
    assert pkt[3:5] == bytes([Cmd.SIM_SET_POSE, 0x3B])
    assert len(pkt) == 3 + 2 + 12 + 2


@pytest.mark.parametrize(
    ("body", "pose"),
    [
        ("07 3B E8 03 0C FE 5A 00", (1000, -500, 90)),  # x as int16 two's complement
        ("07 3B 18 FC 00 00 00 00", (-1000, 0, 0)),  # 0xFC18: -1000 as a 16-bit pattern
        ("07 1B E8 03 F4 01 A6 FF", (-1000, 500, -90)),  # ARIA's 0x1B: a magnitude
    ],
)
def test_seto_pose_arguments_decode_in_one_place(body, pose):
    from p2dx.protocol.commands import parse_command
    from p2dx.protocol.packet import Packet

    raw = bytes.fromhex(body)
    assert parse_command(Packet(raw[0], raw[1:])).pose_args == pose


def test_a_bare_seto_has_no_pose():
    from p2dx.protocol.commands import parse_command
    from p2dx.protocol.packet import Packet

    assert parse_command(Packet(0x07, b"")).pose_args is None
