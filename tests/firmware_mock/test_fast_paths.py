# ruff: noqa: PT018
"""The mock's fast paths give the answers of the plain ones.

Batched ray casting (matrix form, per-cell culling) against a plain-Python ray caster; the
SIP packer against ``encode_sip``; the memoised clearance and the blocked-step shortcut of a
robot pressed against a wall against the same computations done afresh.
"""

from __future__ import annotations

import math
import random

import numpy as np
import pytest

from firmware_mock import MockRobot, Pose, World, load_world
from firmware_mock.sonar import BEAM_RAYS, BEAM_WIDTH_RAD
from p2dx.protocol.sip import encode_sip
from tests.firmware_mock.fm_wire import Driver, H


def ref_ray(world, ox: float, oy: float, ang: float) -> float:
    """Plain-Python first hit (m) of one ray, inf if none."""
    dx, dy = math.cos(ang), math.sin(ang)
    best = math.inf
    for x1, y1, x2, y2 in world.segments.tolist():
        ex, ey = x2 - x1, y2 - y1
        den = dx * ey - dy * ex
        if abs(den) <= 1e-12:
            continue
        wx, wy = x1 - ox, y1 - oy
        t = (wx * ey - wy * ex) / den
        u = (wx * dy - wy * dx) / den
        if t >= 0 and 0 <= u <= 1:
            best = min(best, t)
    for cx, cy, r in world.circles.tolist():
        fx, fy = ox - cx, oy - cy
        b = fx * dx + fy * dy
        c = fx * fx + fy * fy - r * r
        if c <= 0:
            return 0.0
        disc = b * b - c
        if disc >= 0 and -b - math.sqrt(disc) >= 0:
            best = min(best, -b - math.sqrt(disc))
    return best


@pytest.mark.parametrize("name", ["paper", "obstacles", "corridor"])
def test_raycast_matches_plain_python_caster(name):
    w = load_world(name)
    rng = random.Random(5)
    rays = [(rng.uniform(-2, 18), rng.uniform(-2, 8), rng.uniform(-4, 4)) for _ in range(400)]
    got = w.raycast([r[0] for r in rays], [r[1] for r in rays], [r[2] for r in rays])
    for (ox, oy, a), g in zip(rays, got, strict=True):
        e = ref_ray(w, ox, oy, a)
        if math.isinf(e):
            assert math.isinf(g)  # inf, not the largest float
        else:
            assert g == pytest.approx(e, abs=1e-9)
    lim = w.raycast([r[0] for r in rays], [r[1] for r in rays], [r[2] for r in rays], 5.0)
    exp = [ref_ray(w, *r) for r in rays]
    assert all(math.isinf(v) == (e > 5.0) for v, e in zip(lim, exp, strict=True))


def ref_edge_echo(w, ox, oy, heading, half_beam):
    """Plain reference of the mock's edge echoes: the nearest segment end point or circle rim
    inside the cone (|bearing| <= half_beam) that a ray towards it reaches (m), else inf."""
    pts = [(s[0], s[1], 0.0) for s in w.segments] + [(s[2], s[3], 0.0) for s in w.segments]
    pts += [tuple(c) for c in w.circles]
    best = math.inf
    for px, py, r in pts:
        dist = math.hypot(px - ox, py - oy) - r
        ang = math.atan2(py - oy, px - ox)
        bearing = (ang - heading + math.pi) % (2 * math.pi) - math.pi
        if dist > 0 and abs(bearing) <= half_beam and ref_ray(w, ox, oy, ang) >= dist - 1e-3:
            best = min(best, dist)
    return best


def test_an_edge_on_wall_end_between_the_rays_is_heard():
    """A zero-thickness wall seen end-on, 1 m ahead, slips between the cone's rays; the
    transducer still hears its end (a real one hears the whole cone)."""
    from firmware_mock.world import World

    w = World(segments=np.array([[1.0, 0.0, 3.0, 0.0]]))
    ring = MockRobot(w).sonar
    front = min(range(ring.count), key=lambda i: abs(ring.poses[i].heading_rad - 0.0)
                + abs(ring.poses[i].y_m) * 10)
    p = ring.poses[front]
    # shift the robot so the wall's end lies on the transducer axis, between two rays
    y = -p.y_m + 1e-3
    offs = np.linspace(-BEAM_WIDTH_RAD / 2, BEAM_WIDTH_RAD / 2, BEAM_RAYS)
    rays = w.raycast(p.x_m, y + p.y_m, p.heading_rad + offs, ring.max_range_m)
    assert np.isinf(rays).all()  # every ray of the cone misses the wall
    got = ring.measure(w, [(front, 0.0, y, 0.0)])[0]
    assert got == pytest.approx(1.0 - p.x_m, abs=0.01)


def test_sonar_ranges_with_culling_equal_the_plain_cast_everywhere():
    """Every transducer, at poses all over the paper world: culled batch == plain caster
    (rays, then the edge echoes)."""
    robot = MockRobot("paper")
    w, ring = robot.world, robot.sonar
    offs = np.linspace(-BEAM_WIDTH_RAD / 2, BEAM_WIDTH_RAD / 2, BEAM_RAYS)
    rng = random.Random(11)
    for _ in range(60):
        x, y, th = rng.uniform(-0.5, 16.5), rng.uniform(-1.2, 6.7), rng.uniform(-math.pi, math.pi)
        got = ring.measure(w, [(i, x, y, th) for i in range(ring.count)])
        for i, p in enumerate(ring.poses):
            ox = x + math.cos(th) * p.x_m - math.sin(th) * p.y_m
            oy = y + math.sin(th) * p.x_m + math.cos(th) * p.y_m
            e = min(ref_ray(w, ox, oy, th + p.heading_rad + o) for o in offs)
            e = min(e, ref_edge_echo(w, ox, oy, th + p.heading_rad, BEAM_WIDTH_RAD / 2))
            e = min(max(e, ring.min_range_m), ring.max_range_m)
            assert got[i] == pytest.approx(e, abs=1e-9), (x, y, th, i)
    # firings at several poses in one batch (p2os: one pair per 40 ms slot)
    f = [(0, 1.0, 0.2, 0.1), (8, 1.0, 0.2, 0.1), (1, 1.1, 0.3, 0.2), (9, 1.1, 0.3, 0.2)]
    assert ring.measure(w, f) == [ring.measure(w, [x])[0] for x in f]


def test_sip_packer_equals_encode_sip_in_every_state():
    rng = random.Random(3)
    for profile in ("p2os", "mobilesim"):
        r = MockRobot("paper", profile)
        d = Driver(r)
        d.handshake()
        d.send(H("FA FB 06 04 3B 01 00 05 3B"))
        for step in range(40):
            dr = r.drive
            dr.odo_x, dr.odo_y = rng.uniform(-6e4, 6e4), rng.uniform(-6e4, 6e4)
            dr.odo_th = rng.uniform(-math.pi, math.pi)
            dr.v, dr.w = rng.uniform(-1500, 1500), rng.uniform(-300, 300)
            dr.stall_left, dr.stall_right = rng.random() < 0.3, rng.random() < 0.3
            dr.bumpers_front, dr.bumpers_rear = rng.randrange(32), rng.randrange(32)
            dr.rot_mode = "head" if step % 3 == 0 else "vel"
            dr.head_target = rng.uniform(-720, 720)
            r.estopped, r.sonar_on = step % 5 == 0, step % 7 != 0
            r.digout = rng.randrange(256)
            sonar = tuple((i, rng.randrange(0x10000)) for i in range(rng.randrange(17)))
            assert r.sip_packet(sonar) == encode_sip(r.sip(sonar))
        dr.v = dr.w = 0.0
        assert r.sip_packet() == encode_sip(r.sip())


def test_clearance_memo_returns_what_a_fresh_world_computes():
    w = load_world("paper")
    rng = random.Random(8)
    pts = [(rng.uniform(-1, 17), rng.uniform(-1.5, 7)) for _ in range(30)]
    seq = [pts[rng.randrange(len(pts))] for _ in range(300)]  # many repeats
    for x, y in seq:
        assert w.clearance(x, y) == World("fresh", w.segments, w.circles).clearance(x, y)


def test_robot_pressed_against_a_wall_is_the_same_with_and_without_the_shortcut():
    def run(shortcut: bool):
        r = MockRobot("paper", start=Pose(0.0, 1.0, math.pi / 2 - 0.3))
        if not shortcut:
            dr = r.drive
            orig = dr._blocked

            def fresh(nx, ny, nth):
                dr._last_blocked = None
                return orig(nx, ny, nth)

            dr._blocked = fresh
        d = Driver(r)
        d.handshake()
        d.send(H("FA FB 06 04 3B 01 00 05 3B"))
        d.send(H("FA FB 06 0B 3B 2C 01 37 3C"))  # VEL 300 into the corridor's north wall
        d.send(H("FA FB 06 15 3B 14 00 29 3B"))  # RVEL 20
        trace = []
        for _ in range(30):
            d.send(H("FA FB 03 00 00 00"))
            d.run(0.1)
            p = r.true_pose
            dr = r.drive
            trace.append((p.x, p.y, p.theta, dr.bumpers_front, dr.bumpers_rear, r.stalled,
                          r.counters.collisions))
        return trace

    fast, slow = run(True), run(False)
    assert fast == slow
    assert fast[-1][5] and fast[-1][3]  # stalled with a front bumper bit
    assert fast[-1][6] - fast[-2][6] == 10  # every 10 ms tick is a blocked step
