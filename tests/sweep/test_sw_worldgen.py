"""World families: determinism, every world passable and a valid mission."""

import math

import numpy as np
import pytest
import yaml
from click.testing import CliRunner

from cli.main import cli
from firmware_mock.world import load_world
from navfusion.mission_loader import load_mission
from navfusion.worldgen import FAMILIES, generate
from navfusion.worldgen.generate import radii
from navfusion.worldgen.grid import check_passage


@pytest.mark.slow
def test_same_seed_same_bytes_other_seed_other_worlds(tmp_path):
    runner = CliRunner()
    for d in ("a", "b"):
        r = runner.invoke(cli, ["worlds", "all", "--count", "2", "--seed", "3",
                                "--out", str(tmp_path / d)])
        assert r.exit_code == 0, r.output
    a = sorted(p.relative_to(tmp_path / "a") for p in (tmp_path / "a").rglob("*.yaml"))
    b = sorted(p.relative_to(tmp_path / "b") for p in (tmp_path / "b").rglob("*.yaml"))
    assert a == b
    assert len(a) == 2 * 2 * len(FAMILIES)
    for p in a:
        assert (tmp_path / "a" / p).read_bytes() == (tmp_path / "b" / p).read_bytes()
    generate("room", 2, 4, tmp_path / "c")
    assert (tmp_path / "c/room-000.world.yaml").read_bytes() != (
        tmp_path / "a/room/room-000.world.yaml").read_bytes()


@pytest.mark.parametrize("family", sorted(FAMILIES))
@pytest.mark.slow
def test_every_world_is_passable_and_a_valid_mission(tmp_path, family):
    if family == "textured":  # its missions have a camera, refused without OpenCV (docs/flow.md)
        pytest.importorskip("cv2")
    pass_r, turn_r = radii()
    for g in generate(family, 4, 0, tmp_path):
        m = load_mission(g.mission_file)  # raises MissionError if invalid
        w = load_world(m.world)
        meta = yaml.safe_load(g.mission_file.read_text())["meta"]
        assert meta["family"] == family
        for x, y in ((m.start.x, m.start.y), (m.goal.x, m.goal.y)):
            assert w.clearance(x, y)[0] >= turn_r
        # the written world (as the mock reads it) has the passage the mission claims
        c = check_passage(w.segments, w.circles, (m.start.x, m.start.y), (m.goal.x, m.goal.y),
                          pass_radius=pass_r, turn_radius=turn_r, bounds=g.layout.bounds)
        assert c.ok
        assert meta["shortest_path_m"] == pytest.approx(c.length_m, abs=1e-3)
        assert meta["shortest_path_m"] >= math.dist((m.start.x, m.start.y),
                                                    (m.goal.x, m.goal.y)) - 1e-3
        # every corner of the path is footprint-clear in the mock's own geometry
        for x, y in c.points[1:-1]:
            assert w.clearance(x, y)[0] >= pass_r


def test_family_parameters_are_in_their_stated_ranges(tmp_path):
    for g in generate("door", 5, 1, tmp_path):
        walls = np.array(g.layout.walls)
        mid = walls[(walls[:, 0] == walls[:, 2]) & (walls[:, 0] > 0.1)
                    & (walls[:, 0] < walls[:, 0].max() - 0.1)]
        gap = abs(np.sort(mid[:, [1, 3]].ravel())[2] - np.sort(mid[:, [1, 3]].ravel())[1])
        assert 0.9 - 1e-3 <= gap <= 1.4 + 1e-3
    for g in generate("offset", 5, 1, tmp_path):
        assert 0.3 - 1e-3 <= abs(g.layout.goal[1]) <= 0.9 + 1e-3
        assert 3.0 - 1e-3 <= g.layout.goal[0] <= 12.0 + 1e-3


def test_unknown_family_is_a_usage_error(tmp_path):
    r = CliRunner().invoke(cli, ["worlds", "maze", "--out", str(tmp_path)])
    assert r.exit_code == 2
    assert "maze" in r.output


def test_meta_must_be_a_mapping_and_is_reported_with_its_line(tmp_path):
    from navfusion.mission_loader import MissionError

    src = (tmp_path / "m.yaml")
    src.write_text("mission: m\nworld: empty\ngoal: {x: 1, y: 0}\nmeta: 3\n")
    with pytest.raises(MissionError) as ei:
        load_mission(src)
    assert any(":4:" in e and "meta" in e for e in ei.value.errors)
    src.write_text("mission: m\nworld: empty\ngoal: {x: 1, y: 0}\nmeta: {anything: [1, 2]}\n")
    assert load_mission(src).goal.x == 1
