# ruff: noqa: PT018
"""The global planner on a map (inflation, forbidden zones, blocks) and the route that feeds
the fused loop a carrot on the path and replans when the path is blocked."""

from __future__ import annotations

import math

import numpy as np
import pytest

from firmware_mock.aria_map import load_map, parse_map_text
from navfusion.planner import GlobalPlanner, chamfer, geometry_of_map, path_length
from navfusion.route import Route, RouteConfig, _dist_to_polyline, echo_points, route_for_map

INFLATE = 0.3125  # half a P2DX (0.2125 m) + the route's 0.1 m margin


@pytest.fixture(scope="module")
def office():
    m = load_map("office")
    return m, GlobalPlanner(geometry_of_map(m), inflate_m=INFLATE)


def _segments_cross(p, q, a, b) -> bool:
    def orient(u, v, w):
        return (v[0] - u[0]) * (w[1] - u[1]) - (v[1] - u[1]) * (w[0] - u[0])
    return (orient(p, q, a) * orient(p, q, b) < 0) and (orient(a, b, p) * orient(a, b, q) < 0)


def _clearance(planner: GlobalPlanner, path) -> float:
    """Least distance (m) from the path (sampled every 2 cm) to a solid obstacle of the map."""
    g = planner.geom
    best = math.inf
    for a, b in zip(path[:-1], path[1:], strict=False):
        n = max(2, int(math.dist(a, b) / 0.02))
        for t in np.linspace(0, 1, n):
            x, y = a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])
            s = g.segments
            ex, ey = s[:, 2] - s[:, 0], s[:, 3] - s[:, 1]
            u = np.clip(((x - s[:, 0]) * ex + (y - s[:, 1]) * ey) / (ex * ex + ey * ey), 0, 1)
            d = np.hypot(s[:, 0] + u * ex - x, s[:, 1] + u * ey - y).min()
            c = g.circles
            d = min(d, (np.hypot(c[:, 0] - x, c[:, 1] - y) - c[:, 2]).min())
            best = min(best, float(d))
    return best


def test_every_named_place_is_reachable_from_home_with_clearance(office):
    m, planner = office
    home = m.home_pose()[:2]
    for name, p in m.places().items():
        if name == "home":
            continue
        path = planner.plan(home, (p.x, p.y))
        assert path is not None, name
        assert path[0] == home and path[-1] == (p.x, p.y)
        # the body (half-width 0.21 m) fits along the whole path with room to spare
        assert _clearance(planner, path) >= INFLATE - 0.05, name
        assert path_length(path) >= math.dist(home, (p.x, p.y))


def test_the_lab_is_entered_by_its_open_door_not_across_the_forbidden_line(office):
    m, planner = office
    dock, lab = m.places()["dock"], m.places()["lab"]
    # from the dock the east door (x = 22.5 m), right above the lab goal, is the short way in
    path = planner.plan((dock.x, dock.y), (lab.x, lab.y))
    (fl,) = m.forbidden_lines_m()
    a, b = (fl[0], fl[1]), (fl[2], fl[3])
    assert not any(_segments_cross(p, q, a, b) for p, q in zip(path[:-1], path[1:], strict=False))
    text = open(m.source, encoding="utf-8").read().replace("Cairn: ForbiddenLine", "X: Cut")
    open_map = GlobalPlanner(geometry_of_map(parse_map_text(text)), inflate_m=INFLATE)
    shorter = open_map.plan((dock.x, dock.y), (lab.x, lab.y))
    assert path_length(shorter) < path_length(path) - 0.5
    assert any(_segments_cross(p, q, a, b) for p, q in zip(shorter[:-1], shorter[1:],
                                                            strict=False))


def test_a_forbidden_area_is_closed_and_a_goal_inside_one_is_unreachable():
    text = ("2D-Map\nCairn: ForbiddenArea 0 0 0 \"\" ICON \"\" 1000 -3000 2000 3000\n"
            "LINES\n0 -3000 5000 -3000\n0 3000 5000 3000\n0 -3000 0 3000\n5000 -3000 5000 3000\n")
    planner = GlobalPlanner(geometry_of_map(parse_map_text(text)), inflate_m=0.3)
    # the area spans the room wall to wall: no way from the left part to the right part
    assert planner.plan((0.5, 0.0), (4.0, 0.0)) is None
    assert planner.plan((3.0, 0.0), (4.0, 1.0)) is not None


def test_blocking_an_unmapped_obstacle_moves_the_path_and_clear_restores_it(office):
    m, planner = office
    start, goal = (2.0, 7.0), (20.0, 7.0)  # straight down the corridor
    before = planner.plan(start, goal)
    assert all(abs(y - 7.0) < 0.1 for _, y in before)  # straight down the middle
    try:
        # a trolley across the corridor's middle, leaving a way along the north wall
        planner.block([(11.0, y) for y in np.arange(6.0, 7.3, 0.05)], 0.1)
        after = planner.plan(start, goal)
        assert after is not None
        assert max(abs(y - 7.0) for _, y in after) > 0.3  # round the trolley
        assert planner.path_clear(after)
        assert not planner.path_clear(before)
    finally:
        planner.clear_blocks()
    assert planner.plan(start, goal) == before


def test_chamfer_distance_is_close_to_euclidean():
    occ = np.zeros((41, 41), bool)
    occ[20, 20] = True
    d = chamfer(occ, 0.1, 10.0)
    ii, jj = np.mgrid[0:41, 0:41]
    exact = 0.1 * np.hypot(ii - 20, jj - 20)
    assert np.max(np.abs(d - exact) / np.maximum(exact, 0.1)) < 0.09


def test_route_carrot_runs_ahead_and_is_the_goal_at_the_end(office):
    _, planner = office
    events = []
    r = Route(planner, RouteConfig(lookahead_m=0.8), lambda k, d, f: events.append((k, f)))
    assert r.set_goal(3.0, 3.0, 0.2, (2.0, 7.0))
    assert events[0][0] == "plan"
    assert events[0][1]["path"][0] == [2.0, 7.0]
    cx, cy, tol = r.target(2.0, 7.0)
    assert tol == 0.0  # intermediate: the loop never stops on a carrot
    # on the path, 0.8 m along it (a little less as the crow flies: the path bends)
    assert _dist_to_polyline(np.array([[cx, cy]]), np.array(r.path))[0] < 1e-9
    assert 0.6 < math.hypot(cx - 2.0, cy - 7.0) <= 0.8 + 1e-9
    assert r.target(3.0, 3.5) == (3.0, 3.0, 0.2)  # within the lookahead: the goal itself


def test_route_replans_when_an_echo_blocks_the_path_ahead(office):
    _, planner = office
    events = []
    r = Route(planner, RouteConfig(), lambda k, d, f: events.append(k))
    try:
        r.set_goal(20.0, 7.0, 0.2, (2.0, 7.0))
        echo = np.array([[11.0, 7.0], [11.0, 6.9], [11.0, 7.1]])
        # the robot at x = 10 m hears something 1 m ahead, on its path, in free space; not
        # sooner than min_replan_s after the plan
        assert not r.observe(10.0, 7.0, 1.0, echo)
        assert r.observe(10.0, 7.0, 3.5, echo)
        assert events == ["plan", "replan"]
        assert r.replans == 1
        assert all(math.dist(p, (11.0, 7.0)) > 0.3 for p in r.path[1:])
        # an echo off the wall the map already has is not news
        assert not r.observe(10.0, 7.0, 7.0, np.array([[12.0, 8.0]]))
        # the block is forgotten block_ttl_s after it was heard: the straight way is back
        assert planner.blocked.any()
        r._replan((10.0, 7.0), 3.5 + r.config.block_ttl_s + 1.0, "replan")
        assert not planner.blocked.any()
        assert all(abs(y - 7.0) < 0.1 for _, y in r.path[1:])
    finally:
        planner.clear_blocks()


def test_route_replans_when_progress_stalls(office):
    _, planner = office
    r = Route(planner, RouteConfig(stuck_s=5.0))
    r.set_goal(20.0, 7.0, 0.2, (2.0, 7.0))
    assert not r.observe(2.0, 7.0, 0.0, np.zeros((0, 2)))
    assert not r.observe(2.1, 7.0, 4.0, np.zeros((0, 2)))
    assert r.observe(2.1, 7.0, 5.5, np.zeros((0, 2)))
    assert r.replans == 1


def test_echo_points_are_in_the_capture_frame():
    class Mount:
        x_m, y_m, heading_rad = 0.1, 0.0, 0.0

    class Reading:
        def __init__(self, r, stale=False):
            self.range_m, self.stale, self.mount = r, stale, Mount()
            self.robot_pose = (1.0, 2.0, math.pi / 2)

    class Sonar:
        def readings(self):
            return [Reading(1.0), Reading(1.0, stale=True), Reading(4.9)]

    class Obs:
        sonar = Sonar()

    pts = echo_points(Obs())
    assert pts.shape == (1, 2)
    assert pts[0].tolist() == pytest.approx([1.0, 3.1])


def test_route_for_a_map_file_inflates_by_half_width_plus_margin():
    r = route_for_map("office", 0.2125)
    assert r.planner.inflate_m == pytest.approx(0.3125)
