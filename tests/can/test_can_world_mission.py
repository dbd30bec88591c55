"""Low obstacles in the world format, the mission's can: section, and the run that needs it."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from firmware_mock.world import load_world_text, world_geometry
from navfusion.mission_loader import MissionError, load_mission, mission_yaml
from navfusion.sim import simulate
from p2dx.yamlsource import YamlSourceError

DATA = Path(__file__).resolve().parents[1] / "data" / "can"


def test_a_low_box_is_seen_below_the_sonar_plane_only_and_the_body_hits_it():
    w = load_world_text("boxes: [{center: [2, 0], size: [0.2, 0.2], low: true}]\n"
                        "circles: [{center: [0, 3], radius: 0.2}]\n")
    assert float(w.raycast(0.0, 0.0, 0.0)) == float("inf")
    assert float(w.raycast(0.0, 0.0, 0.0, low=True)) == pytest.approx(1.9)
    assert float(w.raycast(0.0, 0.0, 1.5707963)) == pytest.approx(2.8)  # tall: both see it
    assert w.collides(2.0, 0.15, 0.1)  # the body collides with it
    geo = world_geometry(w)
    assert geo["low_segments"] == [0, 1, 2, 3]
    assert geo["low_circles"] == []


def test_a_world_without_low_obstacles_keeps_its_geometry_record():
    assert set(world_geometry(load_world_text("circles: [{center: [0, 3], radius: 0.2}]\n"))) \
        == {"name", "segments", "circles"}


def test_low_must_be_a_boolean_with_file_and_line(tmp_path):
    with pytest.raises(YamlSourceError, match=r":2:.*low must be true or false"):
        load_world_text("boxes:\n  - {center: [2, 0], size: [0.2, 0.2], low: 1}\n", "w.yaml")


def test_the_can_section_loads_and_round_trips():
    m = load_mission(DATA / "kerb_can.yaml")
    assert m.can is not None
    assert [s.id for s in m.can.sensors] == [0, 1, 2, 3, 4]
    assert m.can.interface == "socketcan"
    assert m.can.bitrate == 500000
    text = mission_yaml(m)
    again = DATA / "_roundtrip.yaml"
    try:
        again.write_text(text)
        assert load_mission(again).can == m.can
    finally:
        again.unlink()


def test_a_bad_can_section_names_file_and_line(tmp_path):
    p = tmp_path / "m.yaml"
    p.write_text("goal: {x: 1, y: 0}\ncan:\n  interface: virtual\n  bitrate: 5\n"
                 "  sensors:\n    - {id: 0, x: 0.2}\n    - {id: 1, x: 0.2, y: 0, fov_deg: 0}\n")
    with pytest.raises(MissionError) as e:
        load_mission(p)
    text = str(e.value)
    assert "m.yaml:4: can.bitrate" in text
    assert "m.yaml:6: can.sensors[0] needs 'y'" in text
    assert "m.yaml:7: can.sensors.1.fov_deg" in text


def test_a_sensor_the_layout_lacks_and_a_broken_dbc_are_refused_at_load(tmp_path):
    p = tmp_path / "m.yaml"
    p.write_text("goal: {x: 1, y: 0}\ncan:\n  sensors:\n    - {id: 9, x: 0.2, y: 0}\n")
    with pytest.raises(MissionError, match=r"m\.yaml:4: can\.sensors\.0\.id: the layout has "
                       r"no RANGE_S9"):
        load_mission(p)
    (tmp_path / "bad.dbc").write_text("this is not a DBC\n")
    p.write_text("goal: {x: 1, y: 0}\ncan:\n  dbc: bad.dbc\n  sensors:\n"
                 "    - {id: 0, x: 0.2, y: 0}\n")
    with pytest.raises(MissionError, match=r"m\.yaml:3: can\.dbc: .*bad\.dbc"):
        load_mission(p)


@pytest.mark.slow
def test_the_kerb_collides_without_the_board_and_is_passed_with_it():
    without = simulate(load_mission(DATA / "kerb_sonar.yaml"))
    assert without.outcome == "collision"  # the safety filter is on: it cannot see it either
    with_board = simulate(load_mission(DATA / "kerb_can.yaml"))
    assert with_board.outcome == "goal_reached", with_board.reason


@pytest.mark.slow
def test_a_silent_board_in_the_run_is_logged_and_slows_the_robot(tmp_path):
    from firmware_mock.can_board import CanFault
    from navfusion.plot import can_hits
    from navfusion.telemetry import read_log

    m = load_mission(DATA / "kerb_can.yaml", log=str(tmp_path / "run.jsonl"))
    m = dataclasses.replace(m, limits=dataclasses.replace(m.limits, timeout_s=4.0))
    simulate(m, can_faults=[CanFault("silence", 2.0, duration_s=1.0)])
    log = read_log(tmp_path / "run.jsonl")
    kinds = [e["kind"] for e in log.events]
    assert "can_heartbeat_missed" in kinds
    assert "can_heartbeat_back" in kinds
    t_miss = next(e["t"] for e in log.events if e["kind"] == "can_heartbeat_missed")
    t_back = next(e["t"] for e in log.events if e["kind"] == "can_heartbeat_back")
    during = [c for c in log.cycles if t_miss + 0.5 <= c["t"] < t_back]
    assert during
    assert all(abs(c["cmd"][0]) <= 0.1 + 1e-9 for c in during)
    assert all(any(f.startswith("blind:can:") for f in c["safety"]["flags"]) for c in during)
    assert any(c["can"][0] is not None for c in log.cycles if c["t"] > t_back + 0.3)
    hits = can_hits(log)  # what the plot draws in its own colour: inside the arena's walls
    assert hits
    assert all(-1.05 <= x <= 7.05 and -2.55 <= y <= 2.55 for x, y in hits)


@pytest.mark.slow
def test_the_board_does_not_pin_the_robot_in_the_obstacle_field():
    # with the sonar's memory rule (near points kept while near) one phantom arc end of a
    # side sensor held the robot beside an obstacle until this mission timed out; later, 0.09 m
    # from a post, the side sensors' avoid and the planner turned opposite ways and cancelled
    # (a timeout) until the default's omega slew bound kept the turn it had (issue 12)
    can = load_mission(DATA / "kerb_can.yaml").can
    m = load_mission("obstacles")
    # without the board this mission arrives in ~49 s; twice that is time enough for a fix to
    # show (XPASS), and the pinned robot is not simulated for the file's full 200 s
    m = dataclasses.replace(m, can=can, limits=dataclasses.replace(m.limits, timeout_s=100.0))
    res = simulate(m)
    assert res.outcome == "goal_reached", res.reason
