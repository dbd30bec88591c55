"""The local sonar map (navfusion/localmap.py): the cone model marks the echo's arc and frees
the cone before it, far echoes mark less than near ones, no-echo readings only free, the window
follows the robot with bounded memory, and the snapshot names the cells it marked."""

from __future__ import annotations

import math

import numpy as np

from navfusion.localmap import LocalMap, MapConfig
from p2dx.params import SonarPose

AHEAD = SonarPose(0.0, 0.0, 0.0)


def _lo(m: LocalMap, x: float, y: float) -> float:
    i, j = m.index(x, y)
    return float(m.logodds[i, j])


def test_an_echo_marks_its_arc_and_frees_the_cone_before_it():
    m = LocalMap()
    assert m.add_reading((0.0, 0.0, 0.0), AHEAD, 2.0)
    assert _lo(m, 2.0, 0.0) > 0.0  # on the axis at the range
    assert _lo(m, 2.0, 0.4) > 0.0  # on the arc, off the axis (inside 15 deg)
    assert _lo(m, 2.0, 0.4) < _lo(m, 2.0, 0.0)  # less likely than the axis
    assert _lo(m, 1.0, 0.0) < 0.0  # before the echo: free
    assert _lo(m, 2.5, 0.0) == 0.0  # behind the echo: unknown
    assert _lo(m, 1.0, 1.0) == 0.0  # outside the cone (45 deg off): untouched


def test_a_far_echo_marks_each_cell_less_than_a_near_one():
    near, far = LocalMap(), LocalMap()
    near.add_reading((0.0, 0.0, 0.0), AHEAD, 0.6)
    far.add_reading((0.0, 0.0, 0.0), AHEAD, 2.6)
    assert _lo(far, 2.6, 0.0) < _lo(near, 0.6, 0.0)


def test_no_echo_frees_up_to_the_use_range_and_marks_nothing():
    m = LocalMap()
    m.add_reading((0.0, 0.0, 0.0), AHEAD, 5.0)
    assert not m.occupied().any()
    assert _lo(m, 2.5, 0.0) < 0.0
    assert _lo(m, 3.5, 0.0) == 0.0  # beyond use_range_m (3 m): nothing said


def test_a_blanked_reading_says_nothing():
    m = LocalMap()
    assert not m.add_reading((0.0, 0.0, 0.0), AHEAD, 0.1)
    assert not m.logodds.any()


def test_the_mounting_pose_and_robot_pose_place_the_cone():
    m = LocalMap()
    left = SonarPose(0.1, 0.2, math.pi / 2)
    m.add_reading((1.0, 0.0, math.pi / 2), left, 1.0)  # robot faces +y: the sonar faces -x
    # transducer at (1 - 0.2, 0.1), looking along -x: the echo at x = -0.2
    assert _lo(m, -0.2, 0.1) > 0.0
    assert _lo(m, 1.0, 1.2) == 0.0


def test_evidence_is_clamped_so_the_map_can_change_its_mind():
    cfg = MapConfig()
    m = LocalMap(cfg)
    for _ in range(50):
        m.add_reading((0.0, 0.0, 0.0), AHEAD, 1.0)
    assert _lo(m, 1.0, 0.0) == cfg.l_clamp
    for _ in range(50):  # the obstacle has gone: the cell is seen through
        m.add_reading((0.0, 0.0, 0.0), AHEAD, 5.0)
    assert _lo(m, 1.0, 0.0) < 0.0


def test_the_window_follows_the_robot_and_keeps_what_it_still_covers():
    m = LocalMap()
    m.add_reading((0.0, 0.0, 0.0), AHEAD, 2.0)
    before = _lo(m, 2.0, 0.0)
    shape = m.logodds.shape
    m.follow(3.0, 0.0)  # more than shift_m from the centre: the grid moves
    assert m.logodds.shape == shape  # bounded memory
    assert m.x0 > -0.5 * m.config.size * m.config.cell_m
    assert _lo(m, 2.0, 0.0) == before  # same place in the odometry frame
    m.follow(-20.0, 0.0)  # far away: everything forgotten
    assert not m.logodds.any()


def test_a_batch_equals_the_readings_one_by_one():
    one, batch = LocalMap(), LocalMap()
    rs = [((0.0, 0.0, 0.3), SonarPose(0.1, 0.05, a), r)
          for a, r in ((0.0, 1.2), (0.5, 2.2), (-1.0, 5.0), (3.0, 0.7))]
    for pose, mount, r in rs:
        one.add_reading(pose, mount, r)
    batch.add_readings(rs)
    np.testing.assert_allclose(one.logodds, batch.logodds, atol=1e-6)


def test_the_snapshot_lists_the_marked_cells_where_they_are():
    m = LocalMap()
    m.add_reading((0.0, 0.0, 0.0), AHEAD, 1.5)
    snap = m.snapshot()
    assert snap["cell"] == m.config.cell_m
    assert snap["size"] == m.config.size
    pts = [(snap["x0"] + (j + 0.5) * snap["cell"], snap["y0"] + (i + 0.5) * snap["cell"])
           for i, j, _ in snap["occ"]]
    assert pts
    assert all(abs(math.hypot(x, y) - 1.5) < 0.2 for x, y in pts)


def test_the_snapshot_holds_plain_python_numbers_rounded_to_a_tenth():
    """The log writes it as JSON: ints for the cells, each log-odds the float32 rounded to
    0.1 by numpy and widened exactly (what the log carried before it was built by tolist)."""
    import json

    m = LocalMap()
    for r in (0.9, 1.5, 2.2):
        m.add_reading((0.0, 0.0, 0.3 * r), AHEAD, r)
    occ = m.snapshot()["occ"]
    assert len(occ) > 5
    for i, j, v in occ:
        assert type(i) is int
        assert type(j) is int
        assert type(v) is float
        assert v == float(np.round(m.logodds[i, j], 1))
    assert json.loads(json.dumps(occ)) == occ
