"""SIMSTAT (0x62) and the simulator commands SIM_STAT / SIM_SET_POSE / SIM_RESET (§3, §4.7).

The byte vectors are assembled here field by field with ``struct`` in the order AMRISim's
``sendSIMSTAT`` writes them (two NULs, u32 flags, three u16 intervals, four s32 for x, y, z
(mm) and theta (deg), four s32 of geoposition, three s32 of odometry error), independently of
p2dx's own table, so a wrong field order or width in the codec fails here.
"""

from __future__ import annotations

import math
import struct

import pytest

from p2dx.convert import simstat_si
from p2dx.decode_stream import decode_bytes
from p2dx.protocol.checksum import checksum
from p2dx.protocol.commands import (
    Cmd,
    encode_command,
    encode_raw,
    encode_sim_set_pose,
    parse_command,
)
from p2dx.protocol.framer import Framer
from p2dx.protocol.simstat import SimStat, decode_simstat, encode_simstat
from p2dx.protocol.sip import decode_packet


def _frame(body: bytes) -> bytes:
    c = checksum(body)
    return bytes((0xFA, 0xFB, len(body) + 2)) + body + bytes((c >> 8, c & 0xFF))


def _simstat_bytes(x=1234, y=-5678, z=0, th=-90, flags=0, geo=(0, 0, 0, -1), err=(0, 0, 0)):
    body = bytes((0x62, 0, 0)) + struct.pack("<IHHH", flags, 100, 100, 97)
    body += struct.pack("<iiii", x, y, z, th) + struct.pack("<iiii", *geo)
    body += struct.pack("<iii", *err)
    return _frame(body)


def _one(data: bytes):
    (pkt,) = Framer().feed(data)
    return pkt


def test_simstat_vector_decodes_field_by_field_and_to_si():
    data = _simstat_bytes()
    assert len(data) == 3 + 1 + 56 + 2  # header+count, type, 56 data bytes, checksum
    msg = decode_packet(_one(data))
    assert isinstance(msg, SimStat)
    assert (msg.flags, msg.sim_interval_ms, msg.real_interval_ms, msg.last_interval_ms) == (
        0, 100, 100, 97)
    assert (msg.x_mm, msg.y_mm, msg.z_mm, msg.th_deg) == (1234, -5678, 0, -90)
    assert msg.gps_dop_x100 == -1
    assert msg.problem is None
    assert msg.extra == b""
    si = simstat_si(msg)
    assert si["true_pose"] == pytest.approx([1.234, -5.678, -math.pi / 2])
    assert si["last_interval_s"] == pytest.approx(0.097)
    assert "geo" not in si
    assert "odom_error" not in si
    assert encode_simstat(msg) == data  # the mock's encoder writes the same bytes back


def test_simstat_theta_wraps_and_geo_is_read_only_when_flagged():
    geo = (int(42.9 * 10e6), int(-71.4 * 10e6), 3050, 100)
    si = simstat_si(decode_simstat(_one(_simstat_bytes(th=270, flags=0x2, geo=geo))))
    assert si["true_pose"][2] == pytest.approx(-math.pi / 2)
    assert si["geo"] == pytest.approx({"lat_deg": 42.9, "lon_deg": -71.4, "alt_m": 30.5,
                                       "dop": 1.0})


def test_short_simstat_keeps_what_arrived_and_says_where_it_ends():
    full = _simstat_bytes()
    body = full[3:-2]
    cut = body[: 1 + 2 + 4 + 6 + 4 + 2]  # type, reserved, flags, intervals, x, half of y
    msg = decode_simstat(_one(_frame(cut)))
    assert msg.x_mm == 1234
    assert msg.y_mm is None
    assert not msg.has_pose
    assert msg.problem == "SIMSTAT ends inside y_mm"
    assert msg.extra == cut[-2:]
    assert "true_pose" not in simstat_si(msg)


def test_decode_shows_simstat_and_sim_set_pose_in_si():
    (rec, _counters) = decode_bytes(_simstat_bytes(x=-1500, y=2500, th=45))
    assert rec["name"] == "SIMSTAT"
    assert rec["si"]["true_pose"] == pytest.approx([-1.5, 2.5, math.pi / 4])
    (cmd, _c) = decode_bytes(encode_sim_set_pose(1000, -500, 90), "c2r")
    assert cmd["name"] == "SIM_SET_POSE"
    assert cmd["raw"]["pose"] == [1000, -500, 90]
    assert cmd["si"] == pytest.approx({"x": 1.0, "y": -0.5, "theta": math.pi / 2})


def test_simulator_command_numbers_and_bytes():
    # ARIA's ArCommands: SIM_SET_POSE 224, SIM_RESET 225, SIM_STAT 237 (230 is SIM_LRF_ENABLE)
    assert (Cmd.SIM_SET_POSE, Cmd.SIM_RESET, Cmd.SIM_STAT) == (224, 225, 237)
    assert encode_command(Cmd.SIM_STAT, 2) == _frame(bytes((237, 0x3B, 2, 0)))
    assert encode_command(Cmd.SIM_RESET) == _frame(bytes((225,)))
    with pytest.raises(ValueError, match="SIM_STAT argument 3 is out of range 0..2"):
        encode_command(Cmd.SIM_STAT, 3)
    expect = bytes((224, 0x3B)) + struct.pack("<iii", -1000, 2000, -45)
    assert encode_sim_set_pose(-1000, 2000, -45) == _frame(expect)


@pytest.mark.parametrize("type_byte", [0x00, 0x3B, 0x1B])
def test_sim_set_pose_arguments_whatever_the_ignored_type_byte(type_byte):
    # ARIA writes 0x00 there; the simulators ignore it; the pose is the three int32 after it
    body = bytes((224, type_byte)) + struct.pack("<iii", -1, 70000, 359)
    cp = parse_command(_one(encode_raw(body)))
    assert cp.sim_pose_args == (-1, 70000, 359)
    assert parse_command(_one(encode_raw(bytes((224, 0x3B, 1, 2, 3))))).sim_pose_args is None
