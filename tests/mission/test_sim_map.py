"""`sim` on the office map: from RobotHome the planner's route reaches every named place with
no collision, never crosses a ForbiddenLine nor enters a ForbiddenArea; the log carries the
plan and the map for the plot."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from firmware_mock.aria_map import load_map
from navfusion.mission_loader import load_mission
from navfusion.overrides import parse_goal
from navfusion.sim import simulate
from navfusion.telemetry import read_log

OFFICE = load_map("office")
OFFICE_MISSION = Path(__file__).resolve().parents[2] / "navfusion" / "data" / "missions" / \
    "office.yaml"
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


@pytest.mark.slow
def test_an_obstacle_the_map_does_not_show_is_heard_and_driven_round(tmp_path):
    """The mock simulates a world (the office map plus a trolley in the corridor); the robot
    plans on the map alone, hears the trolley, replans round it, and arrives."""
    world = tmp_path / "trolley.world.yaml"
    world.write_text(f"map: {OFFICE.source}\nboxes: [{{center: [7.0, 6.4], size: [0.6, 0.8]}}]\n",
                     encoding="utf-8")
    log = tmp_path / "t.jsonl"
    mission = tmp_path / "m.yaml"
    text = OFFICE_MISSION.read_text(encoding="utf-8")
    mission.write_text(text.replace("goal: {name: lab, tolerance: 0.2}",
                                    f"goal: room3\nworld: {world}\nlog: {log}"),
                       encoding="utf-8")
    res = simulate(load_mission(mission))
    assert res.outcome == "goal_reached", res.reason
    run = read_log(log)
    assert res.summary["collisions"] == 0
    kinds = [e["kind"] for e in run.events]
    assert "replan" in kinds
    first, *_ = [e["path"] for e in run.events if e["kind"] == "plan"]
    later = [e["path"] for e in run.events if e["kind"] == "replan"]
    # the first plan (the map alone) grazes the trolley (x 6.7..7.3, y 6.0..6.8) closer than
    # the planner's inflation; the replan keeps that clearance from it
    def gap(path):
        return min(math.hypot(max(6.7 - q[0], 0, q[0] - 7.3), max(6.0 - q[1], 0, q[1] - 6.8))
                   for q in _densify(path))
    assert gap(first) < 0.3
    assert gap(later[-1]) >= 0.3


def _densify(path, step=0.05):
    out = []
    for a, b in zip(path[:-1], path[1:], strict=False):
        n = max(2, int(math.dist(a, b) / step))
        out += [(a[0] + (b[0] - a[0]) * k / n, a[1] + (b[1] - a[1]) * k / n) for k in range(n)]
    return out
