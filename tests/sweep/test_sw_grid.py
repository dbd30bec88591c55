"""Passage check and shortest path on hand-made worlds with known answers."""

import math

import numpy as np
import pytest

from navfusion.worldgen.grid import check_passage

NO_SEG = np.zeros((0, 4))
NO_CIRC = np.zeros((0, 3))
R = 0.26  # pass radius (m)


def run(segs, circs, start, goal, bounds, turn=0.4):
    return check_passage(np.array(segs, float).reshape(-1, 4),
                         np.array(circs, float).reshape(-1, 3), start, goal,
                         pass_radius=R, turn_radius=turn, bounds=bounds)


@pytest.mark.parametrize(("start", "goal"), [((0, 0), (5, 0)), ((0, 0), (3, 4)), ((1, 4), (4, 0))])
def test_open_floor_is_the_straight_line(start, goal):
    c = run([], [], start, goal, (-1, -1, 6, 6))
    assert c.ok
    assert c.length_m == pytest.approx(math.dist(start, goal), abs=1e-9)


def test_around_the_end_of_a_wall():
    # wall x = 0, y in [-1, 1]: the shortest path for a disc of R wraps around (0, 1):
    # two tangents of sqrt(d^2 - R^2) and an arc of R * theta (computed below)
    c = run([[0, -1, 0, 1]], [], (-2, 0), (2, 0), (-4, -4, 4, 4))
    d = math.hypot(2, 1)
    tang = math.sqrt(d * d - R * R)
    a1 = math.atan2(-1, -2) % (2 * math.pi) - math.acos(R / d)
    a2 = math.atan2(-1, 2) % (2 * math.pi) + math.acos(R / d) - 2 * math.pi
    exact = 2 * tang + R * (a1 - a2)
    assert c.ok
    assert exact < c.length_m < exact * 1.02  # the grid only overestimates, by < 2 %


def test_gap_narrower_than_the_footprint_is_no_passage():
    # a closed box split by a wall with a 0.4 m gap (< 2 R): no way through
    walls = [[-2, -2, 2, -2], [2, -2, 2, 2], [2, 2, -2, 2], [-2, 2, -2, -2],
             [0, -2, 0, -0.2], [0, 0.2, 0, 2]]
    c = run(walls, [], (-1, 0), (1, 0), (-2.5, -2.5, 2.5, 2.5))
    assert not c.ok
    assert "no passage" in c.problem


def test_gap_wide_enough_is_a_straight_passage():
    walls = [[-2, -2, 2, -2], [2, -2, 2, 2], [2, 2, -2, 2], [-2, 2, -2, -2],
             [0, -2, 0, -0.45], [0, 0.45, 0, 2]]
    c = run(walls, [], (-1, 0), (1, 0), (-2.5, -2.5, 2.5, 2.5))
    assert c.ok
    assert c.length_m == pytest.approx(2.0, abs=1e-9)


def test_start_must_be_clear_for_turning_in_place():
    c = run([[0.3, -1, 0.3, 1]], [], (0, 0), (-2, 0), (-3, -2, 1, 2), turn=0.4)
    assert not c.ok
    assert c.problem.startswith("start")
    assert run([[0.3, -1, 0.3, 1]], [], (0, 0), (-2, 0), (-3, -2, 1, 2), turn=0.29).ok


def test_circle_blocks_the_line():
    c = run([], [[2, 0, 0.5]], (0, 0), (4, 0), (-1, -2, 5, 2))
    assert c.ok
    assert c.length_m > 4.0 + 0.1  # detour round the disc of radius 0.5 + R
