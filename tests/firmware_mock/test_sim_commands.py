"""The mock obeys SIM_STAT, SIM_SET_POSE and SIM_RESET as AMRISim does, byte for byte (§3, §4.7).

Packets are built and read back with the test-side helpers (fm_wire), and the SIMSTAT body is
unpacked here with ``struct`` in AMRISim's ``sendSIMSTAT`` order, not with p2dx's codec.
"""

from __future__ import annotations

import math
import struct
from dataclasses import replace

import pytest

from firmware_mock import MockRobot
from firmware_mock.profiles import P2OS
from firmware_mock.world import Pose
from tests.firmware_mock.fm_wire import Driver, parse_sip, pkt

SIM_STAT_0, SIM_STAT_1, SIM_STAT_2 = pkt("ED3B0000"), pkt("ED3B0100"), pkt("ED3B0200")
SIM_RESET = pkt("E1")
ENABLE_1 = pkt("043B0100")


def sim_set_pose(x_mm: int, y_mm: int, th_deg: int, type_byte: int = 0x00) -> bytes:
    return pkt(bytes((0xE0, type_byte)).hex() + struct.pack("<iii", x_mm, y_mm, th_deg).hex())


def simstat(body: bytes) -> dict:
    """AMRISim's SIMSTAT body, unpacked by hand (56 data bytes after the type)."""
    assert body[0] == 0x62
    assert body[1:3] == b"\x00\x00"
    assert len(body) == 57
    f = struct.unpack_from("<IHHHiiiiiiiiiii", body, 3)
    keys = ("flags", "sim", "real", "last", "x", "y", "z", "th", "lat", "lon", "alt", "gps",
            "ex", "ey", "eth")
    return dict(zip(keys, f, strict=True))


@pytest.fixture
def d():
    drv = Driver(MockRobot("empty", "mobilesim", start=Pose(1.2345, -2.5, math.radians(30)),
                           paced=False))  # TCP, as MobileSim: no 9600-baud UART
    drv.handshake()
    drv.run(0.15)
    return drv


def test_sim_stat_1_sends_one_simstat_with_the_true_pose(d):
    d.send(SIM_STAT_1)
    got = [b for b in d.run(0.25) if b[0] == 0x62]
    assert len(got) == 1
    s = simstat(got[0])
    # x, y truncated to whole mm, theta rounded to whole degrees, no georeference, no z
    assert (s["x"], s["y"], s["z"], s["th"]) == (1234, -2500, 0, 30)
    assert (s["flags"], s["lat"], s["lon"], s["alt"], s["gps"]) == (0, 0, 0, 0, -1)
    assert (s["ex"], s["ey"], s["eth"]) == (0, 0, 0)


def test_sim_stat_2_sends_one_before_every_sip_until_sim_stat_0(d):
    d.send(SIM_STAT_2)
    bodies = d.run(0.5)
    types = [b[0] for b in bodies]
    sips = types.count(0x32)
    assert sips >= 4
    assert types.count(0x62) == sips
    assert all(types[i + 1] == 0x32 for i, t in enumerate(types) if t == 0x62)
    d.send(SIM_STAT_0)
    d.run(0.05)
    assert 0x62 not in [b[0] for b in d.run(0.5)]


@pytest.mark.parametrize("type_byte", [0x00, 0x3B])
def test_sim_set_pose_moves_the_true_pose_and_leaves_odometry(d, type_byte):
    d.send(ENABLE_1 + pkt("0B3B2C01"))  # VEL 300: odometry moves away from 0
    d.run(0.5)
    odo = d.robot.odometry
    d.send(sim_set_pose(-3000, 4000, -135, type_byte))
    d.run(0.01)
    t = d.robot.true_pose  # one 10 ms tick after the jump (at most 3 mm of travel)
    assert (t.x, t.y) == pytest.approx((-3.0, 4.0), abs=0.004)
    assert t.theta == pytest.approx(math.radians(-135))
    o = d.robot.odometry  # odometry went on from where it was: no jump
    assert math.hypot(o.x - odo.x, o.y - odo.y) < 0.004
    assert o.theta == pytest.approx(odo.theta)
    assert d.robot.counters.bad_arguments == 0


def test_sim_reset_goes_back_to_the_start_pose_and_zeroes_odometry(d):
    d.send(ENABLE_1 + pkt("0B3B2C01"))
    d.run(1.0)
    d.send(pkt("0B3B0000"))  # VEL 0: the reset moves the robot, it does not stop it
    d.run(1.0)
    d.send(SIM_RESET)
    d.run(0.01)
    t, o = d.robot.true_pose, d.robot.odometry
    assert (t.x, t.y, t.theta) == pytest.approx((1.2345, -2.5, math.radians(30)), abs=2e-3)
    assert (o.x, o.y) == pytest.approx((0.0, 0.0), abs=2e-3)
    sip = parse_sip([b for b in d.run(0.4) if b[0] == 0x32][-1])
    assert abs(sip.xpos) < 5
    assert abs(sip.ypos) < 5


def test_a_profile_without_simulator_commands_ignores_them():
    real = replace(P2OS, name="p2os-no-sim", sim_commands=False)
    d = Driver(MockRobot("empty", real, start=Pose(1.0, 1.0, 0.0)))
    d.handshake()
    d.run(0.15)
    d.send(SIM_STAT_1 + sim_set_pose(0, 0, 90) + SIM_RESET)
    assert 0x62 not in [b[0] for b in d.run(0.3)]
    assert d.robot.true_pose == Pose(1.0, 1.0, 0.0)
    assert d.robot.counters.unknown_commands == 3
