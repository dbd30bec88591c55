"""`sim` on the office map: from RobotHome the planner's route reaches every named place with
no collision, never crosses a ForbiddenLine nor enters a ForbiddenArea; the log carries the
plan and the map for the plot."""

from __future__ import annotations

import math

import pytest

from firmware_mock.aria_map import load_map
from navfusion.mission_loader import load_mission
from navfusion.overrides import parse_goal
from navfusion.sim import simulate
from navfusion.telemetry import read_log

OFFICE = load_map("office")
PLACES = [n for n in OFFICE.places() if n != "home"]


def _cross(p, q, a, b) -> bool:
    def o(u, v, w):
        return (v[0] - u[0]) * (w[1] - u[1]) - (v[1] - u[1]) * (w[0] - u[0])
    return o(p, q, a) * o(p, q, b) < 0 and o(a, b, p) * o(a, b, q) < 0


def _inside(pt, poly) -> bool:
    x, y = pt
    inside = False
    for k in range(len(poly)):
        (ax, ay), (bx, by) = poly[k], poly[(k + 1) % len(poly)]
        if (ay > y) != (by > y) and x < ax + (y - ay) * (bx - ax) / (by - ay):
            inside = not inside
    return inside


@pytest.mark.slow
@pytest.mark.parametrize("name", PLACES)
def test_sim_reaches_every_named_place_from_home(name, tmp_path):
    log = tmp_path / f"{name}.jsonl"
    m = load_mission("office", goals=[parse_goal(name)], log=str(log))
    res = simulate(m)
    assert res.outcome == "goal_reached", res.reason
    run = read_log(log)
    place = OFFICE.places()[name]
    truth = [c["true_pose"] for c in run.cycles]
    assert math.dist(truth[-1][:2], (place.x, place.y)) <= m.goal.tolerance_m + 0.05
    assert res.summary["collisions"] == 0
    assert not [e for e in run.events if e["kind"] == "collision"]
    (fl,) = OFFICE.forbidden_lines_m()
    a, b = fl[:2], fl[2:]
    assert not any(_cross(p[:2], q[:2], a, b) for p, q in zip(truth[:-1], truth[1:],
                                                              strict=False))
    for area in OFFICE.forbidden_areas_m():
        assert not any(_inside(p[:2], area) for p in truth)
    plans = [e for e in run.events if e["kind"] == "plan"]
    assert len(plans) == 1
    assert plans[0]["path"][-1] == [place.x, place.y]


def test_a_tour_of_named_waypoints_switches_at_each_and_logs_the_names(tmp_path):
    log = tmp_path / "tour.jsonl"
    m = load_mission("office", goals=[parse_goal("room1"), parse_goal("office4")],
                     log=str(log))
    res = simulate(m)
    assert res.outcome == "goal_reached", res.reason
    run = read_log(log)
    reached = [e for e in run.events if e["kind"] == "goal_reached"]
    assert [e["final"] for e in reached] == [False, True]
    assert [w.get("name") for w in run.header["waypoints"]] == ["room1", "office4"]
    assert [e["kind"] for e in run.events if e["kind"] in ("plan", "replan")][:2] == [
        "plan", "plan"]
    assert res.summary["collisions"] == 0
