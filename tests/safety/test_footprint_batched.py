"""p2dx.footprint.distances_to_world: the batched clearance equals the one-pose function."""

from __future__ import annotations

import math

import numpy as np
import pytest

from firmware_mock.world import BUILTIN_WORLDS, load_world
from p2dx.footprint import distance_to_world, distances_to_world, footprint, octagon
from p2dx.params import model_params


@pytest.mark.parametrize("name", [w for w in BUILTIN_WORLDS if w != "empty"])
def test_batched_clearance_is_the_one_pose_clearance_exactly(name):
    fp = footprint(model_params("p2dx"))
    world = load_world(name)
    rng = np.random.default_rng(7)
    lo = np.minimum(world.segments[:, 0:2].min(axis=0), world.segments[:, 2:4].min(axis=0))
    hi = np.maximum(world.segments[:, 0:2].max(axis=0), world.segments[:, 2:4].max(axis=0))
    poses = np.column_stack([rng.uniform(lo[0], hi[0], 600), rng.uniform(lo[1], hi[1], 600),
                             rng.uniform(-math.pi, math.pi, 600)])
    got = distances_to_world(fp, poses, world.segments, world.circles, chunk=97)
    want = [distance_to_world(fp, *p, world.segments, world.circles) for p in poses]
    assert got.tolist() == want
    assert (got == 0.0).any()  # contacts and clear poses both tested
    assert (got > 0.0).any()


def test_batched_clearance_of_a_segment_inside_the_body_and_of_circles():
    fp = octagon(0.2, 0.3, 0.4, 0.15)
    segs = np.array([[-0.05, 0.0, 0.05, 0.0], [2.0, -1.0, 2.0, 1.0]])
    circ = np.array([[0.0, 1.0, 0.25]])
    poses = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.3], [5.0, 5.0, 1.0]])
    got = distances_to_world(fp, poses, segs, circ)
    assert got[0] == 0.0  # the short segment lies inside the body at the origin
    assert got.tolist() == [distance_to_world(fp, *p, segs, circ) for p in poses]
    assert distances_to_world(fp, poses, np.zeros((0, 4)), np.zeros((0, 3))).tolist() == [
        math.inf] * 3
