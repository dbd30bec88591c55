"""`navfusion mock --map`: the mock in an ARIA map, the robot at the map's home."""

from __future__ import annotations

from pathlib import Path

import pytest
from click.testing import CliRunner

import firmware_mock
from cli.main import cli

DATA = Path(__file__).resolve().parents[1] / "data" / "maps"


@pytest.fixture
def robots(monkeypatch):
    """serve_tcp / serve_pty replaced by recorders of the robot they were given."""
    got = []
    monkeypatch.setattr(firmware_mock, "serve_tcp", lambda robot, *a: got.append(robot))
    monkeypatch.setattr(firmware_mock, "serve_pty", lambda robot, *a: got.append(robot))
    return got


def test_mock_on_the_builtin_office_map_starts_at_robot_home(robots):
    r = CliRunner().invoke(cli, ["mock", "--tcp", "0", "--map", "office"])
    assert r.exit_code == 0, r.output
    (robot,) = robots
    pose = robot.true_pose
    assert (pose.x, pose.y, pose.theta) == pytest.approx((2.0, 7.0, 0.0))
    assert robot.world.aria_map.goal_names()[:2] == ["room1", "room2"]


def test_mock_on_a_map_file_home_with_heading(robots):
    r = CliRunner().invoke(cli, ["mock", "--pty", "--map", str(DATA / "small.map")])
    assert r.exit_code == 0, r.output
    pose = robots[0].true_pose
    assert (pose.x, pose.y) == pytest.approx((1.0, 1.0))
    assert pose.theta == pytest.approx(1.5707963, abs=1e-6)


def test_mock_with_a_broken_map_exits_2_naming_file_and_line(robots, tmp_path):
    p = tmp_path / "b.map"
    p.write_text("2D-Map\nLINES\n0 0 1\n", encoding="utf-8")
    r = CliRunner().invoke(cli, ["mock", "--tcp", "0", "--map", str(p)])
    assert r.exit_code == 2
    assert robots == []
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1
    assert f"{p}:3:" in lines[0]
    r = CliRunner().invoke(cli, ["mock", "--tcp", "0", "--map", "nowhere.map"])
    assert r.exit_code == 2
    assert "office" in r.stderr  # the built-in map names
