"""ARIA .map files: the parser, the writer, the round trip, refusals with file:line, and the map
as a mock world (walls from lines, obstacles from points and boxes, the robot at home)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from firmware_mock.aria_map import (
    AriaMap,
    MapObject,
    canonical,
    load_map,
    map_circles_m,
    map_text,
    map_world,
    parse_map,
    parse_map_text,
    world_map,
    write_map,
)
from firmware_mock.world import load_world, load_world_text
from p2dx.yamlsource import YamlSourceError

DATA = Path(__file__).resolve().parents[1] / "data" / "maps"
OFFICE = Path(__file__).resolve().parents[2] / "firmware_mock" / "data" / "maps" / "office.map"
MAPS = sorted(DATA.glob("*.map")) + [OFFICE]


@pytest.mark.parametrize("path", MAPS, ids=lambda p: p.name)
def test_every_test_map_round_trips(path: Path, tmp_path: Path) -> None:
    m = load_map(path)
    out = tmp_path / path.name
    write_map(m, out)
    again = load_map(out)
    assert canonical(m).same_as(again)
    # written once, the text is a fixed point of parse + write
    assert map_text(again) == out.read_text(encoding="utf-8")


def test_shipped_and_generated_maps_are_canonical() -> None:
    for path in (OFFICE, DATA / "dense.map"):
        assert map_text(load_map(path)) == path.read_text(encoding="utf-8"), path


def test_small_map_every_section() -> None:
    m = load_map(DATA / "small.map")
    assert m.intro == "2D-Map"
    assert m.resolution_mm == 50
    assert m.lines.shape == (5, 4)
    assert m.points.shape == (6, 2)
    places = m.places()
    assert list(places) == ["home", "charger", "far room", "window"]
    assert places["far room"].theta is None  # a plain Goal has no heading
    assert places["window"].theta == pytest.approx(math.radians(-45.5))
    assert places["window"].line == 21
    assert m.home_pose() == pytest.approx((1.0, 1.0, math.pi / 2))
    assert m.goal_names() == ["far room", "window"]
    # the extra description after the name is kept for the writer
    assert [o.extra for o in m.objects if o.name == "window"] == [('"look outside"',)]
    assert m.forbidden_lines_m() == [(3.0, 0.0, 3.0, 1.5)]
    # ForbiddenArea: from/to rotated by theta about the map origin (ARIA's rule)
    (area,) = m.forbidden_areas_m()
    c, s = math.cos(math.radians(30)), math.sin(math.radians(30))
    assert area[0] == pytest.approx((4.0 * c - 0.5 * s, 4.0 * s + 0.5 * c))
    # a declared sector type with Sim.Obstacle=true is a box as Sim.BoxObstacle is
    assert [o.name for o in m.box_objects()] == ["box", "crate"]
    crate = next(o for o in m.objects if o.name == "crate").corners_m()
    assert crate[0] == pytest.approx((5.5, 1.0))
    assert ("CustomInfo", 'keep "this line" as it is') in m.metadata


def test_home_falls_back_to_dock_then_none() -> None:
    base = "2D-Map\nCairn: Dock 500 700 45 \"\" ICON \"d\"\nCairn: Goal 1 2 0 \"\" ICON \"g\"\n"
    assert parse_map_text(base).home_pose() == pytest.approx((0.5, 0.7, math.pi / 4))
    assert parse_map_text("2D-Map\nLINES\n0 0 1000 0\n").home_pose() is None


def test_intros_of_every_version_and_blank_lines() -> None:
    for intro in ("2D-Map", "2D-Map-Ex", "2D-Map-Ex2", "2D-Map-Ex4"):
        m = parse_map_text(f"\n{intro}\n\nNumPoints: 1\nDATA\n\n10 20\n")
        assert m.intro == intro
        assert m.points.tolist() == [[10.0, 20.0]]


BAD = [
    ("not a map\n", 1, "not an ARIA map"),
    ("", None, "empty map file"),
    ("2D-Map\nMinPos 0 0\n", 2, "expected 'Key: value'"),
    ("2D-Map\nCairn: Goal 10 20 0 \"\" ICON\n", 2, "at least 7 fields"),
    ("2D-Map\nCairn: Goal ten 20 0 \"\" ICON \"a\"\n", 2, "X (mm) must be a number"),
    ("2D-Map\nCairn: Goal 1 2 0 \"\" ICON \"a\n", 2, "quote is not closed"),
    ("2D-Map\nCairn: ForbiddenArea 0 0 0 \"\" ICON \"\"\n", 2, "needs from/to corners"),
    ("2D-Map\nCairn: ForbiddenLine 0 0 0 \"\" ICON \"\" 1 2 x 4\n", 2, "4 numbers"),
    ("2D-Map\nCairn: Goal 1 2 0 \"\" ICON \"a\"\nCairn: Dock 1 2 0 \"\" ICON \"a\"\n", 3,
     "already used at line 2"),
    ("2D-Map\nResolution: -5\n", 2, "Resolution must be a positive number"),
    ("2D-Map\nLINES\n0 0 1000\n", 3, "LINES line must be 4 numbers"),
    ("2D-Map\nDATA\n0 0\n1 nan\n", 4, "DATA line must be 2 numbers"),
    ("2D-Map\nDATA\n0 0\nCairn: Goal 1 2 0 \"\" ICON \"a\"\n", 4, "metadata goes before"),
    ("2D-Map\nDATA\n0 0\nSICK_DATA\n", 4, "sensor sections"),
]


@pytest.mark.parametrize(("text", "line", "message"), BAD, ids=[b[2] for b in BAD])
def test_malformed_maps_are_refused_with_file_and_line(
    text: str, line: int | None, message: str, tmp_path: Path
) -> None:
    p = tmp_path / "bad.map"
    p.write_text(text, encoding="utf-8")
    with pytest.raises(YamlSourceError) as exc:
        load_map(p)
    first = exc.value.errors[0]
    assert first.file == str(p)
    assert first.line == line
    assert message in first.message
    where = f"{p}:{line}: " if line is not None else f"{p}: "
    assert str(first).startswith(where)


def test_every_problem_is_listed_not_only_the_first() -> None:
    text = "2D-Map\nResolution: x\nLINES\n1 2 3\n0 0 1 1\n4 5\n"
    with pytest.raises(YamlSourceError) as exc:
        parse_map_text(text, "m.map")
    assert [e.line for e in exc.value.errors] == [2, 4, 6]


def test_a_missing_file_names_it() -> None:
    with pytest.raises(YamlSourceError, match="no such map file"):
        load_map("/nonexistent/x.map")


def test_parser_streams_from_any_iterable_of_lines() -> None:
    def gen():
        yield "2D-Map\n"
        yield "DATA\n"
        for k in range(1000):
            yield f"{k} {-k}\n"

    m = parse_map(gen(), "gen")
    assert m.points.shape == (1000, 2)
    assert m.points[-1].tolist() == [999.0, -999.0]


def test_writer_adds_the_box_declaration_mobilesim_needs() -> None:
    m = AriaMap(objects=[MapObject("Sim.BoxObstacle", 0, 0, 0.0, name="b",
                                   from_to=(0, 0, 500, 500))])
    text = map_text(m)
    assert "MapInfo: SectorType Name=Sim.BoxObstacle" in text
    assert '"Sim.Obstacle=yes"' in text
    assert [o.name for o in parse_map_text(text).box_objects()] == ["b"]


# ---------------------------------------------------------------------- the map as a world
def test_points_on_a_line_are_left_out_points_off_it_kept() -> None:
    m = parse_map_text("2D-Map\nResolution: 100\nLINES\n0 0 1000 0\nDATA\n500 0\n500 40\n"
                       "500 60\n1200 0\n")
    assert map_circles_m(m)[:, :2].tolist() == [[0.5, 0.06], [1.2, 0.0]]


def test_office_as_a_world_walls_points_boxes_and_home() -> None:
    m = load_map(OFFICE)
    w = map_world(m)
    assert w.start.x == pytest.approx(2.0)
    assert w.start.y == pytest.approx(7.0)
    assert len(w.segments) == len(m.lines) + 4 * len(m.box_objects())
    # the points of the walls' scan lie on the LINES and are left out; the cabinet's are not
    assert len(m.points) == 1527
    assert len(w.circles) == 64
    assert np.allclose(w.circles[:, 2], 0.05)  # Resolution 100 mm: discs 100 mm across
    # a wall stops a ray; a table (a box obstacle) too
    assert w.raycast(2.0, 7.0, -math.pi / 2)[()] == pytest.approx(1.0)
    assert w.raycast(10.5, 3.0, math.pi / 2)[()] == pytest.approx(1.0)
    # the cabinet in room3 is only in the point cloud, and still stops a ray
    assert w.raycast(15.0, 0.6, 0.0)[()] == pytest.approx(16.8 - 15.0 - 0.05, abs=1e-6)


def test_load_world_takes_a_map_file_and_a_world_file_may_name_one(tmp_path: Path) -> None:
    w = load_world(str(OFFICE))
    assert w.aria_map is not None
    assert w.aria_map.goal_names()[0] == "room1"
    yml = tmp_path / "w.yaml"
    yml.write_text(f"world: extra\nmap: {OFFICE}\nwalls: [[[1, 1], [2, 1]]]\n", encoding="utf-8")
    w2 = load_world(str(yml))
    assert len(w2.segments) == len(w.segments) + 1
    assert w2.start == w.start
    yml.write_text(f"map: {OFFICE}\nstart: {{x: 3, y: 7}}\n", encoding="utf-8")
    assert load_world(str(yml)).start.x == 3.0
    with pytest.raises(YamlSourceError, match=r"<string>:1: no such map file"):
        load_world_text("map: nowhere.map\n")


def test_a_yaml_world_exported_as_a_map_keeps_its_obstacles(tmp_path: Path) -> None:
    w = load_world("paper")
    m = world_map(w)
    p = tmp_path / "paper.map"
    write_map(m, p)
    back = map_world(load_map(p))
    assert back.start.x == pytest.approx(w.start.x)
    assert back.start.y == pytest.approx(w.start.y)
    # every ray sees the exported obstacles within a few cm: circles become polygons that
    # circumscribe them (never smaller), corners are rounded to whole mm
    ang = np.linspace(-math.pi, math.pi, 73)
    for ox, oy in ((0.0, 0.0), (8.0, 2.0), (14.0, 4.0)):
        a = w.raycast(ox, oy, ang, 30.0)
        b = back.raycast(ox, oy, ang, 30.0)
        fin = np.isfinite(a)
        assert np.array_equal(fin, np.isfinite(b))
        assert np.all(b[fin] <= a[fin] + 5e-3)
        assert np.all(a[fin] - b[fin] < 0.03)
