"""The world check demands a passage the safety filter can admit (docs/sweep.md "Passable for
the filter"): a gap the footprint fits but the filter's margin and slack do not is redrawn, the
corridor family keeps its 20 worlds with obstacles on the centre line, and the default
navigator takes a gap just over that width in simulated time without touching it."""

from __future__ import annotations

from pathlib import Path

import pytest

from navfusion.mission_loader import load_mission
from navfusion.safety.guard import filter_clearance_m
from navfusion.sim import simulate
from navfusion.worldgen import generate
from navfusion.worldgen.families import Layout
from navfusion.worldgen.generate import check_layout, radii
from navfusion.worldgen.grid import check_passage
from p2dx.params import model_params

HALF_WIDTH = model_params("p2dx").robot_width_m / 2.0
WALL_X = 4.0
GAP_Y = 0.3  # off the centre line: the way through is the gap, not the start's heading


def _gap_layout(width: float) -> Layout:
    """A 2.26 m corridor closed by a 0.1 m wall across it, but for one gap of ``width`` (m)."""
    lay = Layout()
    lay.rect(-1.0, -1.13, 8.0, 1.13)
    lo, hi = GAP_Y - width / 2, GAP_Y + width / 2
    lay.box(WALL_X, (-1.13 + lo) / 2, 0.1, lo + 1.13)
    lay.box(WALL_X, (1.13 + hi) / 2, 0.1, 1.13 - hi)
    lay.place((0.0, 0.0, 0.0), (7.0, 0.0))
    return lay


def test_the_filter_needs_more_than_the_footprint_and_its_margin():
    c = filter_clearance_m()
    # margin 0.05 + stored-echo slack 0.063 + integration 0.003 + carving tolerance 0.05
    assert c == pytest.approx(0.166, abs=0.002)
    assert 2 * (HALF_WIDTH + c) == pytest.approx(0.758, abs=0.004)


@pytest.mark.parametrize("width", [0.67, 0.70, 0.74])
def test_a_gap_the_footprint_fits_but_the_filter_cannot_admit_is_refused(width):
    lay = _gap_layout(width)
    pass_r, turn_r = radii()
    alone = check_passage(lay.segments(), lay.circle_array(), lay.start[:2], lay.goal,
                          pass_radius=pass_r, turn_radius=turn_r, bounds=lay.bounds)
    assert alone.ok  # the footprint's 0.525 m band goes through
    chk = check_layout(lay)
    assert not chk.ok
    assert "safety filter" in chk.problem


def test_a_gap_wide_enough_for_the_filter_passes_with_the_footprint_length():
    lay = _gap_layout(0.80)
    chk = check_layout(lay)
    assert chk.ok, chk.problem
    pass_r, turn_r = radii()
    alone = check_passage(lay.segments(), lay.circle_array(), lay.start[:2], lay.goal,
                          pass_radius=pass_r, turn_radius=turn_r, bounds=lay.bounds)
    assert chk.length_m == alone.length_m  # the time bound is the footprint band's


def test_the_corridor_family_keeps_twenty_worlds_with_obstacles_on_the_centre_line(tmp_path):
    worlds = generate("corridor", 20, 0, tmp_path)
    assert len(worlds) == 20
    for g in worlds:
        assert check_layout(g.layout).ok
        centres = [b[1] for b in g.layout.boxes] + [c[1] for c in g.layout.circles]
        assert centres, g.name
        assert all(abs(y) <= 0.1 + 1e-9 for y in centres), g.name
    # world 9 used to be a post and a box leaving 0.67 and 0.74 m: no longer drawn
    w9 = next(g for g in worlds if g.name == "corridor-009")
    assert (7.79, 0.058, 0.338) not in w9.layout.circles


@pytest.mark.slow
def test_the_default_navigator_takes_an_off_centre_gap_just_wider_than_the_filter_needs(
        tmp_path: Path):
    lay = _gap_layout(0.80)
    world = tmp_path / "gap.world.yaml"
    boxes = "".join(f"  - {{center: [{b[0]}, {b[1]}], size: [{b[2]}, {b[3]}], heading_deg: 0}}\n"
                    for b in lay.boxes)
    walls = "".join(f"  - [[{w[0]}, {w[1]}], [{w[2]}, {w[3]}]]\n" for w in lay.walls)
    world.write_text(f"world: gap\nwalls:\n{walls}boxes:\n{boxes}")
    mission = tmp_path / "gap.yaml"
    mission.write_text(
        "mission: gap\nrobot: {port: mock, baud: 9600, model: p2dx}\n"
        f"world: {world}\nstart: {{x: 0.0, y: 0.0, heading_deg: 0}}\n"
        "goal: {x: 7.0, y: 0.0, tolerance: 0.3}\nlimits: {timeout_s: 60}\n"
        "fusion: {preset: default, method: dif}\nseed: 0\n")
    log = tmp_path / "gap.jsonl"
    r = simulate(load_mission(mission, log=str(log)))
    assert r.outcome == "goal_reached", r.summary
    # the wall is closed but for the gap: reaching the goal is going through it
    assert r.summary["collisions"] == 0
    assert r.summary["min_clearance_m"] > 0.0
