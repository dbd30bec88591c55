"""A map and goal names as a sweep family: one valid mission per goal, from the map's home,
with its family and shortest passage in meta; bad names refused before anything runs."""

from __future__ import annotations

from pathlib import Path

import pytest

from navfusion.mission_loader import load_mission
from navfusion.sweep import expand
from navfusion.sweep.map_family import map_missions, split_target
from navfusion.sweep.spec import read_meta

DATA = Path(__file__).resolve().parents[1] / "data" / "maps"


def test_split_target_forms():
    assert split_target("office") == ("office", [])
    assert split_target("office:room1, lab") == ("office", ["room1", "lab"])
    assert split_target("x/y.map:a") == ("x/y.map", ["a"])
    assert split_target("door") is None
    assert split_target("missions/paper.yaml") is None


def test_map_missions_one_per_goal_valid_and_measured(tmp_path):
    files = map_missions("office:room1,kitchen", tmp_path)
    assert [f.name for f in files] == ["office-room1.yaml", "office-kitchen.yaml"]
    for f, name in zip(files, ("room1", "kitchen"), strict=True):
        m = load_mission(f)
        assert m.goal.name == name
        assert (m.start.x, m.start.y) == (2.0, 7.0)  # the map's RobotHome
        assert not m.fusion.controllers[2].enabled  # the office mission's map tuning
        meta = read_meta(f)
        assert meta["family"] == "office"
        assert meta["goal"] == name
    # the shortest passage is at least the straight line, and not much more here
    room1 = read_meta(files[0])["shortest_path_m"]
    assert 4.1 <= room1 <= 5.0


def test_all_goals_when_none_are_named(tmp_path):
    names = [f.stem for f in map_missions("office", tmp_path)]
    assert names == ["office-room1", "office-room2", "office-room3", "office-lab",
                     "office-office4", "office-kitchen", "office-meeting"]


def test_a_goal_the_planner_cannot_reach_is_refused(tmp_path):
    # small.map: the gap to the far room is narrowed by the forbidden area below the pass
    # width of the footprint
    with pytest.raises(ValueError, match=r"small.map: no path on the map from home to 'far room'"):
        map_missions(str(DATA / "small.map"), tmp_path)


def test_unknown_goal_names_are_refused_with_the_known_places(tmp_path):
    with pytest.raises(ValueError, match=r"unknown place\(s\) roomx .*room1, room2"):
        map_missions("office:room1,roomx", tmp_path)
    with pytest.raises(ValueError, match="no such map file"):
        map_missions("nowhere.map:a", tmp_path)


def test_expand_takes_a_map_target_as_a_family(tmp_path):
    specs = expand(["office:room1,lab"], methods=["dif", "average"], seeds=1,
                   worlds_dir=tmp_path)
    assert [s.run_id for s in specs] == [
        "office/office-room1/dif/s0/file/-", "office/office-room1/average/s0/file/-",
        "office/office-lab/dif/s0/file/-", "office/office-lab/average/s0/file/-"]
    assert all(s.family == "office" for s in specs)
    assert specs[0].shortest_path_m == read_meta(tmp_path / "office" / "office-room1.yaml")[
        "shortest_path_m"]
