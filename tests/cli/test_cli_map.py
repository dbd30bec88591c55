"""`navfusion map show|check|export`: what a map holds, file:line refusals, a world as a map."""

from __future__ import annotations

from pathlib import Path

from click.testing import CliRunner

from cli.main import cli
from firmware_mock.aria_map import load_map, map_world
from firmware_mock.world import load_world


def _run(*args):
    return CliRunner().invoke(cli, ["map", *args])


def test_show_lists_home_places_zones_and_boxes():
    r = _run("show", "office")
    assert r.exit_code == 0, r.output
    assert "home:      (2, 7, 0 deg)" in r.output
    assert "place:     'lab' GoalWithHeading (22.5, 2.5, -90 deg)" in r.output
    assert "forbidden: line (21.9, 6) - (23.1, 6)" in r.output
    assert r.output.count("box:") == 2


def test_check_refuses_a_broken_map_with_file_line_and_exit_2(tmp_path):
    p = tmp_path / "b.map"
    p.write_text("2D-Map\nCairn: Goal 1 2\nLINES\n1 2 3 4\n", encoding="utf-8")
    r = _run("check", str(p))
    assert r.exit_code == 2
    assert r.stderr.strip() == f"{p}:2: a Cairn needs at least 7 fields (Type X Y Theta " \
        f"\"desc\" Icon \"Name\"), got 3"
    ok = _run("check", "office")
    assert ok.exit_code == 0
    assert "19 lines, 1527 points" in ok.output


def test_export_a_world_then_the_mock_loads_the_map(tmp_path):
    out = tmp_path / "corridor.map"
    r = _run("export", "corridor", "-o", str(out))
    assert r.exit_code == 0, r.output
    w = load_world("corridor")
    back = map_world(load_map(out))
    assert len(back.segments) == len(w.segments)
    assert (back.start.x, back.start.y) == (w.start.x, w.start.y)
    assert _run("export", "nope", "-o", str(tmp_path / "x.map")).exit_code == 2
    assert not Path(tmp_path / "x.map").exists()
