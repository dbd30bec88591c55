"""The compiled collision test (firmware_mock/clearance_compiled.py) returns
p2dx.footprint.distance_to_world's float exactly: at random poses and at poses grazing the
obstacles in shipped and generated worlds, with segments and circles inside the body, and in
a mock run (the same bytes and poses with it on and off)."""

from __future__ import annotations

import math
import random
from pathlib import Path

import numpy as np
import pytest

from firmware_mock import World, load_world
from p2dx.footprint import distance_to_world, footprint
from p2dx.params import model_params

pytest.importorskip("numba")

from firmware_mock.clearance_compiled import distance_to_world as compiled  # noqa: E402

FP = footprint(model_params("p2dx"))


def _worlds(tmp: Path) -> list[World]:
    from navfusion.worldgen import generate

    out = [load_world(n) for n in ("paper", "obstacles", "corridor")]
    for fam in ("corridor", "door", "trap", "room"):
        out += [load_world(m.world_file) for m in generate(fam, 1, 1, tmp / fam)]
    return out


def _grazing(rng: random.Random, w: World) -> tuple[float, float, float]:
    """A pose whose footprint is near an obstacle: in contact, just clear or overlapping."""
    if len(w.circles) and rng.random() < 0.3:
        cx, cy, r = w.circles[rng.randrange(len(w.circles))]
        a, dist = rng.uniform(-math.pi, math.pi), rng.uniform(0.0, r + 0.45)
        return cx + dist * math.cos(a), cy + dist * math.sin(a), rng.uniform(-4, 4)
    x1, y1, x2, y2 = w.segments[rng.randrange(len(w.segments))]
    u, off = rng.random(), rng.uniform(-0.45, 0.45)
    nx, ny = y1 - y2, x2 - x1
    n = math.hypot(nx, ny) or 1.0
    return (x1 + u * (x2 - x1) + off * nx / n, y1 + u * (y2 - y1) + off * ny / n,
            rng.uniform(-4, 4))


def test_the_same_float_at_random_and_grazing_poses(tmp_path):
    rng = random.Random(7)
    contacts = clear = 0
    for w in _worlds(tmp_path):
        segs = w.segments
        lo = np.minimum(segs[:, 0:2].min(axis=0), segs[:, 2:4].min(axis=0)) - 1.0
        hi = np.maximum(segs[:, 0:2].max(axis=0), segs[:, 2:4].max(axis=0)) + 1.0
        for k in range(1500):
            if k % 2:
                pose = _grazing(rng, w)
            else:
                pose = (rng.uniform(lo[0], hi[0]), rng.uniform(lo[1], hi[1]),
                        rng.uniform(-4, 4))
            want = distance_to_world(FP, *pose, w.segments, w.circles)
            assert compiled(FP, *pose, w.segments, w.circles) == want, pose
            contacts += want == 0.0
            clear += 0.0 < want < 0.05
    assert contacts > 500  # the contact answers were compared
    assert clear > 200  # and the near misses, where a last bit would show


def test_obstacles_inside_the_body_and_an_empty_world():
    # a short wall and a post entirely under the robot: no edge touches them, inside() decides
    w = World("inside", segments=np.array([[0.0, -0.05, 0.05, 0.05], [5.0, 5.0, 6.0, 5.0]]),
              circles=np.array([[0.02, 0.0, 0.01], [3.0, 0.0, 0.2]]))
    for pose in [(0.0, 0.0, 0.0), (0.01, 0.02, 1.0), (2.4, 0.0, 0.0), (0.5, 0.0, 3.0)]:
        assert compiled(FP, *pose, w.segments, w.circles) == distance_to_world(
            FP, *pose, w.segments, w.circles)
    assert compiled(FP, 0.0, 0.0, 0.0, w.segments, w.circles) == 0.0
    empty = World()
    assert compiled(FP, 1.0, 2.0, 0.3, empty.segments, empty.circles) == math.inf
    only_posts = World("posts", circles=np.array([[1.0, 0.0, 0.1]]))
    assert compiled(FP, 0.0, 0.0, 0.0, only_posts.segments, only_posts.circles) == (
        distance_to_world(FP, 0.0, 0.0, 0.0, only_posts.segments, only_posts.circles))


def test_a_mock_run_into_walls_is_the_same_with_the_compiled_test(monkeypatch):
    import firmware_mock.clearance_compiled as cc
    from tests.firmware_mock.test_plain_ticks import drive_script, play

    script = drive_script(2, 600)
    calls = []

    def spy(*a):
        calls.append(a)
        return compiled(*a)

    monkeypatch.setattr(cc, "distance_to_world", spy)
    on = play(True, script, compiled=True)
    assert len(calls) > 100  # the mock's collision tests went through the compiled one
    monkeypatch.setattr(cc, "distance_to_world", distance_to_world)  # numpy's in its place
    off = play(True, script, compiled=True)
    assert on == off
    assert on[-1][1][16] > 0  # it did hit walls: the test decided something
