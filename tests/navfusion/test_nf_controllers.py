"""The paper's controllers on synthetic states."""

from __future__ import annotations

import math

import pytest

from navfusion.config import ControllerSpec, LawSpec
from navfusion.controllers import (
    AvoidController,
    CorridorController,
    avoid_law,
    corridor_law,
    estimate_corridor,
    goal_law,
    sonar_table,
)
from navfusion.controllers.flow import FlowController, flow_law
from navfusion.laws import make_law
from p2dx.params import model_params
from tests.navfusion.nf_helpers import FREE, P2DX_RING, World, make_state, propose, ranges_with

P = model_params("p2dx")
ID_LAW = make_law(LawSpec("inverse_distance", {}))
TABLE = sonar_table(0.08, math.radians(70.0))


def _unicycle_goal(x, y, th, gx, gy, steps=3000, dt=0.05):
    for _ in range(steps):
        v, w, rho, _ = goal_law(x, y, th, gx, gy, 0.5, 1.0, 1.0, 0.0)
        assert v >= 0.0
        x += v * math.cos(th) * dt
        y += v * math.sin(th) * dt
        th += w * dt
    return math.hypot(gx - x, gy - y)


@pytest.mark.parametrize("k", range(16))
def test_goal_law_converges_from_many_starts(k):
    ang = 2 * math.pi * k / 16
    x, y = 4.0 * math.cos(ang), 4.0 * math.sin(ang)
    th = ang * 3.0 + 1.0  # headings all around, including facing away from the goal
    assert _unicycle_goal(x, y, th, 0.5, -0.3) < 0.05


def test_goal_law_turns_in_place_when_goal_is_behind():
    v, w, _, alpha = goal_law(0, 0, 0, -3.0, 0.1, 0.5, 1.0, 1.0)
    assert v == 0.0  # no blind reversing
    assert abs(w) > 2.0
    v, w, *_ = goal_law(0, 0, 0, 3.0, 1.0, 0.5, 1.0, 1.0)
    assert v > 0.0
    assert w > 0.0  # goal on the left -> turn left


def test_goal_law_rho0_sets_the_slow_down():
    v1, *_ = goal_law(0, 0, 0, 0.5, 0, 0.5, 1.0, 1.0)
    v2, *_ = goal_law(0, 0, 0, 0.5, 0, 0.5, 1.0, 0.1)
    assert v1 == pytest.approx(0.5 * math.tanh(0.5))
    assert v2 > 0.49
    assert goal_law(0, 0, 0, 0.05, 0, 0.5, 1.0, 1.0, tolerance=0.1)[:2] == (0.0, 0.0)


def test_sonar_table_is_the_seed_in_si():
    assert TABLE[0] == pytest.approx((0.2, -math.radians(28.0)))
    assert TABLE[2] == pytest.approx((0.04, -math.radians(140.0)))
    assert TABLE[3] == pytest.approx((0.04, math.radians(140.0)))


@pytest.mark.parametrize("i", [1, 2, 3, 4, 5, 6])
def test_each_obstacle_sonar_turns_away(i):
    """An echo on sonar i alone makes w turn away from that sonar's heading."""
    p, _ = avoid_law(ranges_with(**{f"s{i}": 0.7}), TABLE, ID_LAW)
    heading = P.sonar_poses[i].heading_rad
    assert p.info_omega > 0.0
    assert p.omega * heading < 0.0
    assert p.v == pytest.approx(TABLE[i - 1][0])


def test_free_space_avoid_is_silent_with_the_ramp_but_not_with_the_seed_law():
    p, _ = avoid_law(ranges_with(), TABLE, ID_LAW)
    assert (p.info_v, p.info_omega) == (0.0, 0.0)
    p, _ = avoid_law(ranges_with(), TABLE, make_law(LawSpec("distance", {})))
    assert p.info_v > 0.0
    assert p.v == pytest.approx(0.12)  # the seed's free-space pull (docs/fusion.md §2.12)


def test_avoid_fusion_weights_closer_sonars_more():
    p, _ = avoid_law(ranges_with(s2=0.5, s5=1.2), TABLE, ID_LAW)
    assert p.omega < 0.0  # the closer obstacle on the left wins: turn right


def test_dead_ahead_tie_break_does_not_cancel():
    r = ranges_with(s3=0.8, s4=0.8)
    off, _ = avoid_law(r, TABLE, ID_LAW, tie_break=False)
    assert abs(off.omega) < 1e-9  # the seed's symmetric cancellation
    on, sign = avoid_law(r, TABLE, ID_LAW, tie_break=True)
    assert abs(on.omega) > 2.0
    assert sign != 0
    # more obstacle on the left (sonar 2 too) -> turn right
    p, sign = avoid_law(ranges_with(s2=0.9, s3=0.8, s4=0.8), TABLE, ID_LAW)
    assert p.omega < -1.0
    assert sign == -1


def test_tie_break_hysteresis_keeps_the_side_then_resets():
    ctrl = AvoidController(ControllerSpec("avoid", LawSpec("inverse_distance", {})), P2DX_RING)
    first = propose(ctrl, make_state(), ranges_with(s3=0.8, s4=0.8))
    side = 1 if first.omega > 0 else -1
    # the other side becomes slightly (< 30 %) more cluttered: keep the choice
    worse = "s4" if side < 0 else "s3"
    r = dict(s3=0.8, s4=0.8)
    r[worse] = 0.75
    again = propose(ctrl, make_state(), ranges_with(**r))
    assert again.omega * side > 0
    # much more cluttered on the chosen side: switch
    r = {"s3": 0.8, "s4": 0.8, ("s1" if side > 0 else "s6"): 0.3,
         ("s2" if side > 0 else "s5"): 0.3}
    switched = propose(ctrl, make_state(), ranges_with(**r))
    assert switched.omega * side < 0
    propose(ctrl, make_state(), ranges_with())
    assert ctrl.sign == 0


def test_corridor_estimator_recovers_offset_and_heading():
    world = World(segments=[((-10, 1.0), (10, 1.0)), ((-10, -1.0), (10, -1.0))])
    for y, th in [(0.0, 0.0), (0.3, 0.0), (-0.2, 0.1), (0.1, -0.2)]:
        r = world.ranges(0.0, y, th)
        est = estimate_corridor(r[0], r[15], r[7], r[8])
        assert est is not None
        assert est.x_t == pytest.approx(y, abs=1e-9)
        assert est.th_t == pytest.approx(th, abs=1e-9)


def test_corridor_inactive_without_corridor():
    assert estimate_corridor(FREE, FREE, 1.0, 1.0) is None
    assert estimate_corridor(None, 1.0, 1.0, 1.0) is None
    ctrl = CorridorController(ControllerSpec("corridor", LawSpec("estimator", {})), P)
    p = propose(ctrl, make_state(v=0.3), ranges_with())
    assert (p.info_v, p.info_omega) == (0.0, 0.0)
    world = World(segments=[((-10, 1.0), (10, 1.0)), ((-10, -1.0), (10, -1.0))])
    p = propose(ctrl, make_state(v=0.3), world.ranges(0, 0, math.radians(40)))
    assert (p.info_v, p.info_omega) == (0.0, 0.0)  # heading error beyond 30 deg


def test_corridor_law_steers_back_to_the_axis():
    world = World(segments=[((-50, 1.0), (50, 1.0)), ((-50, -1.0), (50, -1.0))])
    ctrl = CorridorController(ControllerSpec("corridor", LawSpec("estimator", {})), P)
    x, y, th, v, dt = 0.0, 0.45, 0.0, 0.3, 0.1
    p = propose(ctrl, make_state(x=x, y=y, theta=th, v=v), world.ranges(x, y, th))
    assert p.omega < 0.0  # left of the axis -> turn right
    assert p.info_omega > 0.0
    for _ in range(400):
        p = propose(ctrl, make_state(x=x, y=y, theta=th, v=v), world.ranges(x, y, th))
        x += v * math.cos(th) * dt
        y += v * math.sin(th) * dt
        th += p.omega * dt
    assert abs(y) < 0.03
    assert abs(th) < 0.02


def test_corridor_law_lyapunov_sign():
    assert corridor_law(0.0, 0.2, 0.3, 1.0, 2.5) < 0.0
    assert corridor_law(-0.3, 0.0, 0.3, 1.0, 2.5) > 0.0


def test_flow_law_steers_away_from_the_nearer_wall():
    w, var = flow_law(0.5, 0.3, 0.01, 0.01)
    assert w == pytest.approx(-0.25)  # -k (F_L - F_R) / (F_L + F_R): left nearer -> turn right
    assert flow_law(0.3, 0.5, 0.01, 0.01)[0] == pytest.approx(0.25)
    # worse flow, or a de-rotation error, means a larger variance
    assert flow_law(0.5, 0.3, 0.05, 0.05)[1] > var
    assert flow_law(0.5, 0.3, 0.01, 0.01, sigma_rot=0.05)[1] > var
    assert flow_law(0.02, 0.02, 0.01, 0.01) is None  # too little flow: silent
    assert flow_law(0.5, 0.3, math.inf, 0.01) is None  # one side unmeasured (blank wall)
    assert FlowController.name == "flow"
