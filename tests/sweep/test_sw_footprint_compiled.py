"""The compiled footprint distances (p2dx/footprint_compiled.py) give the numpy path's
figures bit for bit: one pose (the mock's collision test) and the minimum over whole tracks
(the summary's clearance), in random worlds where the body touches, crosses, swallows and
clears segments and circles, and along generated worlds' shortest paths."""

from __future__ import annotations

import math

import numpy as np
import pytest

from navfusion.metrics import footprint_clearance
from p2dx import footprint_compiled as compiled
from p2dx.footprint import distance_to_world, distances_to_world, footprint
from p2dx.params import model_params

pytest.importorskip("numba")

FP = footprint(model_params("p2dx"))


def _world(rng):
    n = int(rng.integers(0, 25))
    a = rng.uniform(-3, 3, (n, 2))
    segs = np.concatenate([a, a + rng.normal(0, 1.0, (n, 2))], axis=1)
    if n > 2:
        segs[0, 2:] = segs[0, :2]  # a point-like segment
        segs[1, 2:] = segs[1, :2] + [0.05, 0.0]  # a short one, swallowed near the centre
    m = int(rng.integers(0, 6))
    circs = np.concatenate([rng.uniform(-3, 3, (m, 2)), rng.uniform(0.02, 0.8, (m, 1))], axis=1)
    return segs, circs


def _track(rng, n):
    xy = np.cumsum(rng.normal(0, 0.15, (n, 2)), axis=0)
    th = rng.uniform(-4, 4) + np.cumsum(rng.normal(0, 0.3, n))
    return np.column_stack([xy, th])


@pytest.mark.parametrize("seed", range(6))
def test_each_pose_gives_the_numpy_value(seed):
    rng = np.random.default_rng(seed)
    values = set()
    for _ in range(20):
        segs, circs = _world(rng)
        poses = _track(rng, 40)
        want = distances_to_world(FP, poses, segs, circs)
        for p, w in zip(poses, want, strict=True):
            got = compiled.min_distance_to_world(FP, p[None, :], segs, circs)
            assert got == w
            assert math.copysign(1.0, got) == 1.0  # never -0.0
            one = distance_to_world(FP, *p, segs, circs)  # math's cos and sin
            assert compiled.distance_to_world(FP, *p, segs, circs) == one
        values.update(np.round(want, 2).tolist())
    assert 0.0 in values  # contact and overlap were exercised
    assert len(values) > 50  # and a spread of clearances


@pytest.mark.parametrize("seed", range(6))
def test_whole_tracks_give_the_numpy_minimum(seed, monkeypatch):
    rng = np.random.default_rng(100 + seed)
    for _ in range(20):
        segs, circs = _world(rng)
        poses = _track(rng, int(rng.integers(1, 700)))
        got = {}
        for choice in ("numpy", "numba"):
            monkeypatch.setenv("NAVFUSION_KERNELS", choice)
            got[choice] = footprint_clearance(FP.to_list(), poses.tolist(), segs.tolist(),
                                              circs.tolist())
        assert got["numba"] == got["numpy"]
        assert got["numpy"] == float(distances_to_world(FP, poses, segs, circs).min())


def test_generated_worlds_along_their_shortest_paths(tmp_path, monkeypatch):
    from firmware_mock.world import load_world
    from navfusion.mission_loader import load_mission
    from navfusion.worldgen import generate
    from navfusion.worldgen.generate import radii
    from navfusion.worldgen.grid import check_passage

    rng = np.random.default_rng(7)
    checked = 0
    for fam in ("door", "trap", "corridor", "room"):
        for g in generate(fam, 2, 0, tmp_path / fam):
            m = load_mission(str(g.mission_file))
            w = load_world(m.world)
            pass_r, _ = radii("p2dx")
            xs = [m.start.x, m.goal.x, *w.segments[:, 0], *w.segments[:, 2]]
            ys = [m.start.y, m.goal.y, *w.segments[:, 1], *w.segments[:, 3]]
            chk = check_passage(w.segments, w.circles, (m.start.x, m.start.y),
                                (m.goal.x, m.goal.y), pass_radius=pass_r, turn_radius=0.0,
                                bounds=(min(xs) - 1, min(ys) - 1, max(xs) + 1, max(ys) + 1))
            pts = np.array(chk.points)
            t = np.linspace(0.0, 1.0, 30)
            path = np.concatenate([a + t[:, None] * (b - a)
                                   for a, b in zip(pts[:-1], pts[1:], strict=True)])
            path += rng.normal(0, 0.2, path.shape)  # off the path: some poses in the walls
            th = rng.uniform(-math.pi, math.pi, len(path))
            poses = np.column_stack([path, th])
            got = {}
            for choice in ("numpy", "numba"):
                monkeypatch.setenv("NAVFUSION_KERNELS", choice)
                got[choice] = footprint_clearance(FP.to_list(), poses.tolist(),
                                                  w.segments.tolist(), w.circles.tolist())
            assert got["numba"] == got["numpy"]
            for p in poses:
                d = distance_to_world(FP, *p, w.segments, w.circles)
                assert compiled.distance_to_world(FP, *p, w.segments, w.circles) == d
            checked += 1
    assert checked == 8


def _same(a: float, b: float) -> bool:
    return a == b or (math.isnan(a) and math.isnan(b))


@pytest.mark.filterwarnings("ignore::RuntimeWarning")  # numpy's, on nan and inf
def test_non_finite_input_is_left_to_the_numpy_path():
    segs = np.array([[0.0, 1.0, 2.0, 1.0]])
    none = np.zeros((0, 3))
    poses = np.array([[0.0, 0.0, 0.0], [math.nan, 0.0, 0.0]])
    want = distances_to_world(FP, poses, segs, none).min()
    assert math.isnan(want)
    assert _same(compiled.min_distance_to_world(FP, poses, segs, none), want)
    for far in ([[0.0, math.inf, 1.0, 1.0]], [[0.0, 0.5, 1.0, math.nan]]):
        far = np.array(far)
        assert _same(compiled.distance_to_world(FP, 0.0, 0.0, 0.0, far, none),
                     distance_to_world(FP, 0.0, 0.0, 0.0, far, none))
    assert _same(compiled.distance_to_world(FP, 0.0, math.nan, 0.0, segs, none),
                 distance_to_world(FP, 0.0, math.nan, 0.0, segs, none))
    assert compiled.min_distance_to_world(FP, np.zeros((0, 3)), segs, none) == math.inf


def test_the_mocks_drive_moves_and_collides_the_same_with_the_compiled_test(tmp_path):
    from firmware_mock.physics import Drive, Pose
    from firmware_mock.world import load_world
    from navfusion.mission_loader import load_mission
    from navfusion.worldgen import generate

    g = generate("door", 1, 0, tmp_path)[0]
    m = load_mission(str(g.mission_file))
    w = load_world(m.world)
    start = Pose(m.start.x, m.start.y, m.start.theta)
    drives = [Drive(world=w, start=start, compiled=c) for c in (False, True)]
    rng = np.random.default_rng(3)
    for k in range(8000):
        if k % 400 == 0:  # a new command now and then: drives into walls, turns, backs off
            v, om = float(rng.choice([600.0, 600.0, -300.0])), float(rng.uniform(-40, 40))
        for d in drives:
            d.v_set, d.w_set = v, om
            d.step(0.01, True)
        a, b = drives
        assert (a.x, a.y, a.theta, a.collisions, a._free) == (b.x, b.y, b.theta,
                                                               b.collisions, b._free)
    assert drives[0].collisions > 10  # the walls were hit, and tested near and far


def test_a_point_on_the_bodys_edge_is_left_to_numpy():
    # numpy's matrix product and the kernel's sum of two products round differently in the
    # last bit (found by review: this segment end lies on an octagon's edge to within an
    # ulp, numpy calls it inside, 0.0, the plain sum said 1e-12 away)
    from p2dx.footprint import octagon

    fp = octagon(0.21, 0.21, 0.38, 0.12)
    seg = np.array([[-0.23056171035514397, 0.055485682611621415,
                     -0.6880395665990481, 0.2572628147313982]])
    none = np.zeros((0, 3))
    want = distance_to_world(fp, 0.0, 0.0, 0.37, seg, none)
    assert compiled.one_pose(fp.vertices, fp.normals, fp.offsets, fp.r_max, 0.0, 0.0,
                             math.cos(0.37), math.sin(0.37), seg, none) == -1.0
    assert compiled.distance_to_world(fp, 0.0, 0.0, 0.37, seg, none) == want
    poses = np.array([[0.0, 0.0, 0.37], [1.0, 0.0, 0.0]])
    assert compiled.min_distance_to_world(fp, poses, seg, none) == \
        float(distances_to_world(fp, poses, seg, none).min())
    # a circle whose centre lies on the edge's bound: the same
    lx, ly = -0.23056171035514397, 0.055485682611621415
    circ = np.array([[lx * math.cos(0.37) - ly * math.sin(0.37),
                      lx * math.sin(0.37) + ly * math.cos(0.37), 0.01]])
    assert compiled.distance_to_world(fp, 0.0, 0.0, 0.37, np.zeros((0, 4)), circ) == \
        distance_to_world(fp, 0.0, 0.0, 0.37, np.zeros((0, 4)), circ)
