# ruff: noqa: PT018
"""Missions on an ARIA map: map:, goals and waypoints by place name, --goal NAME, start at the
map's home, unknown names refused with file:line and the list of known places."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from navfusion.mission_loader import MissionError, load_mission, mission_yaml, parse_goal
from p2dx.yamlsource import load_yaml_text

DATA = Path(__file__).resolve().parents[1] / "data" / "maps"


def _write(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "m.yaml"
    p.write_text(text, encoding="utf-8")
    return p


def test_named_goals_resolve_to_the_map_places_and_start_at_home(tmp_path):
    p = _write(tmp_path, "map: office\nwaypoints:\n  - room1\n  - {name: kitchen, "
               "tolerance: 0.3}\n  - [1, 2]\n")
    m = load_mission(p)
    assert m.map is not None and m.map.endswith("office.map") and m.world == m.map
    assert [(w.x, w.y, w.tolerance_m, w.name) for w in m.waypoints] == [
        (3.0, 3.0, 0.2, "room1"), (11.0, 11.5, 0.3, "kitchen"), (1.0, 2.0, 0.2, None)]
    assert (m.start.x, m.start.y, m.start.heading_deg) == (2.0, 7.0, 0.0)


def test_a_map_file_relative_to_the_mission_and_an_explicit_start(tmp_path):
    (tmp_path / "maps").mkdir()
    (tmp_path / "maps" / "s.map").write_bytes((DATA / "small.map").read_bytes())
    p = _write(tmp_path, "map: maps/s.map\nstart: {x: 2, y: 1}\ngoal: far room\n")
    m = load_mission(p)
    assert m.map == str(tmp_path / "maps" / "s.map")
    assert (m.start.x, m.start.y) == (2.0, 1.0)
    assert (m.goal.x, m.goal.y, m.goal.name) == (4.5, 3.0, "far room")
    # no start: the map's RobotHome, heading included
    m2 = load_mission(_write(tmp_path, "map: maps/s.map\ngoal: window\n"))
    assert (m2.start.x, m2.start.y) == (1.0, 1.0)
    assert m2.start.theta == pytest.approx(math.pi / 2)


def test_unknown_place_is_refused_with_line_and_the_known_names(tmp_path):
    p = _write(tmp_path, "map: office\nwaypoints:\n  - room1\n  - kitchn\n")
    with pytest.raises(MissionError) as exc:
        load_mission(p)
    (msg,) = exc.value.problems if hasattr(exc.value, "problems") else (str(exc.value),)
    assert f"{p}:4:" in msg
    assert "unknown place 'kitchn'" in msg and "did you mean 'kitchen'" in msg
    assert "room1, room2, room3, lab, office4, kitchen, meeting" in msg


def test_a_name_without_a_map_and_a_broken_map_are_reported_once(tmp_path):
    with pytest.raises(MissionError, match=r"m.yaml:1: goal names the place 'room1', but the "
                       r"mission has no map"):
        load_mission(_write(tmp_path, "goal: room1\n"))
    bad = tmp_path / "bad.map"
    bad.write_text("2D-Map\nLINES\n1 2 3\n", encoding="utf-8")
    with pytest.raises(MissionError) as exc:
        load_mission(_write(tmp_path, f"map: {bad}\ngoal: room1\n"))
    text = str(exc.value)
    assert f"{bad}:3:" in text and "LINES line must be 4 numbers" in text
    assert "unknown place" not in text  # the map's problem, not a cascade
    # a world besides the map: the mock simulates the world, the robot plans on the map
    m = load_mission(_write(tmp_path, "map: office\nworld: paper\ngoal: room1\n"))
    assert m.world == "paper"
    assert m.map.endswith("office.map")
    assert "world: paper" in mission_yaml(m)


def test_goal_option_takes_a_name_with_or_without_tolerance(tmp_path):
    g = parse_goal("room1")
    assert g.name == "room1" and g.tolerance_m is None and math.isnan(g.x)
    assert parse_goal("far room,0.4").name == "far room"
    assert parse_goal("far room,0.4").tolerance_m == 0.4
    assert parse_goal("3,4").name is None
    with pytest.raises(ValueError, match="TOL must be > 0"):
        parse_goal("room1,0")
    p = _write(tmp_path, "map: office\ngoal: {name: room1, tolerance: 0.5}\n")
    m = load_mission(p, goals=[parse_goal("lab"), parse_goal("meeting,0.3")])
    assert [(w.name, w.tolerance_m) for w in m.waypoints] == [("lab", 0.5), ("meeting", 0.3)]
    with pytest.raises(MissionError, match=r"--goal kitchn: unknown place 'kitchn'"):
        load_mission(p, goals=[parse_goal("kitchn")])


def test_merged_mission_yaml_keeps_the_names_and_reloads(tmp_path):
    m = load_mission(_write(tmp_path, "map: office\nwaypoints: [room2, lab]\n"))
    text = mission_yaml(m)
    assert "map: " in text and "world:" not in text and "name: lab" in text
    again = _write(tmp_path, text)
    m2 = load_mission(again)
    assert m2.waypoints == m.waypoints and m2.start == m.start
    assert load_yaml_text(text).data["waypoints"][0] == {"name": "room2", "tolerance": 0.2}
