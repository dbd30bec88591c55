# ruff: noqa: PT018
"""Worlds, sonar geometry, collisions, baud budget, fault injection, SimLink."""

from __future__ import annotations

import math

import pytest

from firmware_mock import Faults, MockRobot, SimLink, load_world, load_world_text
from p2dx.clock import SimClock
from p2dx.footprint import placed as footprint_placed
from p2dx.yamlsource import YamlSourceError
from tests.firmware_mock.fm_wire import Driver, H, parse_sip

WALL = """
world: wall
walls: [[[2, -5], [2, 5]]]
"""


def test_builtin_worlds_and_paper_goal_free():
    for n in ("empty", "paper", "corridor", "obstacles"):
        load_world(n)
    w = load_world("paper")
    assert w.start.x == 0 and w.goal == (15.0, 5.0)
    assert w.clearance(15, 5)[0] > 1.0 and w.clearance(0, 0)[0] > 0.25
    c = load_world("corridor")
    assert c.raycast(0, 0, math.pi / 2) == pytest.approx(1.0)
    assert c.raycast(0, 0, -math.pi / 2) == pytest.approx(1.0)


def test_raycast_segments_boxes_circles():
    w = load_world_text(
        "walls: [[[2, -5], [2, 5]]]\n"
        "boxes: [{center: [0, 3], size: [1, 1], heading_deg: 45}]\n"
        "circles: [{center: [-3, 0], radius: 0.5}]\n"
    )
    r = w.raycast([0, 0, 0, 0], [0, 0, 0, 0], [0, math.pi / 2, math.pi, -math.pi / 2], 10)
    assert r[0] == pytest.approx(2.0)
    assert r[1] == pytest.approx(3 - math.sqrt(0.5))  # diamond corner
    assert r[2] == pytest.approx(2.5)
    assert math.isinf(r[3])


@pytest.mark.parametrize(
    ("text", "line", "msg"),
    [
        ("world: x\nwals: []\n", 2, "unknown key 'wals'"),
        ("boxes:\n  - {center: [1, 1], size: [-1, 1]}\n", 2, "positive"),
        ("circles:\n  - center: [1, 1]\n    radius: big\n", 3, "must be a number"),
        ("walls:\n  - [[0, 0], [1]]\n", 2, "point"),
    ],
)
def test_world_validation_errors_have_file_line(text, line, msg):
    with pytest.raises(YamlSourceError) as e:
        load_world_text(text, "w.yaml")
    assert str(e.value).startswith(f"w.yaml:{line}:") and msg in str(e.value)


def _sonar_ranges(robot, cycles=5):
    d = Driver(robot)
    d.handshake()
    got = {}
    for _ in range(cycles):
        d.send(H("FA FB 03 00 00 00"))
        for b in d.run(0.1):
            for num, rng in parse_sip(b).sonar:
                got[num] = rng
    return got


def test_sonar_ranges_against_hand_geometry():
    w = load_world_text(WALL)
    got = _sonar_ranges(MockRobot(w))
    assert sorted(got) == list(range(16))  # full ring within 0.5 s
    # sonar 3 at (0.166, 0.027), heading 10 deg; 30 deg cone as rays -15..+15 around it:
    # rays at -5, 2.5, 10, 17.5, 25 deg: 2.5 is nearest the wall normal
    exp3 = (2 - 0.166) / math.cos(math.radians(2.5))
    assert got[3] * 0.268 == pytest.approx(exp3 * 1000, abs=0.3)
    # sonar 4 at (0.166, -0.027), heading -10 deg: same by symmetry
    assert got[4] == got[3]
    # sonar 1 at (0.114, 0.119), heading 50: the 35 deg ray: (2 - 0.114) / cos 35
    assert got[1] * 0.268 == pytest.approx((2 - 0.114) / math.cos(math.radians(35)) * 1000, abs=0.3)
    # side and rear sonars see nothing within 5 m -> max range 5000 mm in raw units
    for i in (0, 7) + tuple(range(8, 16)):
        assert got[i] == round(5000 / 0.268)


def test_sonar_firing_order_banks_and_per_sip_subset():
    d = Driver(MockRobot())
    d.handshake()
    per_sip = []
    for _ in range(8):
        d.send(H("FA FB 03 00 00 00"))
        per_sip += [[n for n, _ in parse_sip(b).sonar] for b in d.run(0.1)]
    flat = [n for s in per_sip for n in s]
    assert all(len(s) in (4, 6) for s in per_sip[1:])
    # one of each bank fires together, in order 0..7 / 8..15
    assert flat[:8] == [0, 8, 1, 9, 2, 10, 3, 11]


def test_sonar_off():
    d = Driver(MockRobot())
    d.handshake()
    d.send(H("FA FB 06 1C 3B 00 00 1C 3B"))  # SONAR 0
    d.run(0.15)
    s = [parse_sip(b) for b in d.run(0.3)]
    assert s and all(x.sonar == [] and x.flags & 0x1E == 0 for x in s)


def test_mobilesim_all_sonar_each_cycle_and_extended_fields():
    d = Driver(MockRobot("paper", profile="mobilesim"))
    d.handshake()
    d.run(0.15)
    s = parse_sip(d.run(0.1)[-1])
    assert [n for n, _ in s.sonar] == list(range(16))
    assert s.sonar[0][1] == 1364  # p3dx RangeConvFactor 1: mm, wall at y = 1.5, sonar y 0.136
    assert len(s.tail) == 5 + 11  # GRIP..DIGOUT, then BATTERYX10..STATE_OF_CHARGE
    assert s.tail[5:7] == (130).to_bytes(2, "little") and s.tail[14] == 0x81  # -127 degC


def test_collision_raises_stall_and_bumper_bits():
    w = load_world_text("walls: [[[1, -5], [1, 5]]]")
    r = MockRobot(w)
    d = Driver(r)
    d.handshake()
    d.send(H("FA FB 06 04 3B 01 00 05 3B"))
    d.send(H("FA FB 06 0B 3B 2C 01 37 3C"))
    last = None
    for _ in range(40):
        d.send(H("FA FB 03 00 00 00"))
        for b in d.run(0.1):
            last = parse_sip(b)
    assert r.true_pose.x == pytest.approx(0.79, abs=0.01)  # front face 0.210 m from the axle
    assert last.stall & 0x0101 == 0x0101  # both wheels stalled
    assert last.stall & 0x3E00  # a front bumper bit (9-13)
    assert last.stall & 0x003E == 0
    assert r.counters.collisions > 0
    d.send(H("FA FB 06 0B 1B 2C 01 37 1C"))  # back off: stall clears
    for _ in range(10):
        d.send(H("FA FB 03 00 00 00"))
        for b in d.run(0.1):
            last = parse_sip(b)
    assert last.stall == 0 and r.true_pose.x < 0.75


def _spin_next_to_wall(y_wall: float) -> MockRobot:
    # robot at the origin facing +x, a wall along x at y = y_wall (left side); spin CCW
    w = load_world_text(f"walls: [[[-3, {y_wall}], [3, {y_wall}]]]")
    r = MockRobot(w)
    d = Driver(r)
    d.handshake()
    d.send(H("FA FB 06 04 3B 01 00 05 3B"))  # ENABLE 1
    d.send(H("FA FB 06 15 3B 2D 00 42 3B"))  # RVEL 45 deg/s
    for _ in range(60):
        d.send(H("FA FB 03 00 00 00"))
        d.run(0.1)
    return r


def test_spin_next_to_a_wall_collides_with_the_swinging_rear_corner():
    # 0.25 m from the side: clear of the 0.2125 m half-width and of the old 0.25 m disc, but
    # the rear corners (-0.301, +-0.120) swing out to r_max = 0.324 m from the axle
    r = _spin_next_to_wall(0.25)
    assert r.counters.collisions > 0
    assert r.stalled
    p = r.true_pose
    assert abs(p.x) < 1e-9 and abs(p.y) < 1e-9  # it turned in place
    fp = r.drive.footprint
    corners = footprint_placed(fp, p.x, p.y, p.theta)
    k = int(corners[:, 1].argmax())
    assert corners[k, 1] == pytest.approx(0.25, abs=0.01)  # that corner reached the wall
    assert fp.vertices[k, 0] < -0.2  # and it is a rear corner
    assert fp.r_max == pytest.approx(math.hypot(0.301, 0.120))


def test_spin_clear_of_the_swing_radius_never_collides():
    r = _spin_next_to_wall(0.33)  # beyond r_max = 0.324 m
    assert r.counters.collisions == 0
    assert abs(r.true_pose.theta) > 0.0


def test_baud_budget_never_exceeded():
    r = MockRobot("paper", profile="mobilesim")  # 16 readings per SIP: 89 bytes each
    d = Driver(r)
    d.handshake()
    for _ in range(5):
        d.send(H("FA FB 06 12 3B 01 00 13 3B"))  # CONFIG floods: 124 bytes each
    total = 0
    t0 = r.now
    for _ in range(300):  # 3 s in 10 ms steps
        r.advance_to(r.now + 0.01 + 1e-9)
        out = r.read_output()
        assert len(out) <= 960 * 0.01 + 1  # 9600 baud = 960 bytes/s
        total += len(out)
    assert total <= 960 * (r.now - t0) + 1
    assert total > 0.8 * 960 * 3  # and the line was nearly full
    assert r.counters.tx_dropped > 0  # a UART cannot queue forever


def test_fault_injection_drop_and_disconnect():
    f = Faults()
    f.add("drop", at_s=0.45, duration_s=0.3)  # drops SIPs at 0.5, 0.6, 0.7
    f.add("disconnect", at_s=2.0)
    r = MockRobot(faults=f)
    d = Driver(r)
    d.handshake()
    received = 0
    for _ in range(15):
        received += sum(1 for b in d.run(0.1) if b[0] in (0x32, 0x33))
    in_flight = 1 if r.output_queued else 0
    assert r.counters.sips_sent - received - in_flight == 3
    clock = SimClock(r.now)
    link = SimLink(r, clock)
    from p2dx.errors import LinkClosed

    def drain():
        while True:
            link.read(100, 0.5)

    with pytest.raises(LinkClosed):
        drain()


def test_simlink_read_advances_sim_time_and_respects_timeout():
    r = MockRobot()
    clock = SimClock()
    link = SimLink(r, clock)
    link.write(H("FA FB 03 00 00 00"))
    assert link.read(6, 1.0) == H("FA FB 03 00 00 00")
    assert clock.now() == pytest.approx(6 / 960, abs=0.011)  # 6 bytes at 9600 baud
    t = clock.now()
    assert link.read(10, 0.3) == b""  # waiting robot says nothing
    assert clock.now() == pytest.approx(t + 0.3)
    # wrong client baud: the robot cannot understand the client
    link.set_baud(38400)
    link.write(H("FA FB 03 01 00 01"))
    assert link.read(10, 0.2) == b""
    assert r.counters.garbage_bytes > 0
