"""The SIP cycle's raw readings (``SonarRing.raw_ranges``, Python floats) are the integers the
numpy path gives (``SonarRing.ranges``, then ``rint`` and the 0xFFFF cap), noise and dropout
drawn alike, on both casters; ``World.near_view`` is ``near`` plus ``near_edges``."""

from __future__ import annotations

import math
import random

import numpy as np
import pytest

from firmware_mock.sonar import SonarRing
from firmware_mock.world import World, load_world
from p2dx.params import model_params

POSES = model_params("p2dx").sonar_poses


def numpy_raw(ring: SonarRing, world, groups, conv: float) -> list[int]:
    """What MockRobot._sip_cycle computed before raw_ranges (numpy on the array)."""
    ranges = ring.ranges(world, groups)
    return np.minimum(np.rint(ranges * 1000.0 / conv), 0xFFFF).astype(int).tolist()


def random_groups(rng: random.Random, lo, hi) -> list:
    x, y = rng.uniform(lo[0], hi[0]), rng.uniform(lo[1], hi[1])
    th = rng.uniform(-math.pi, math.pi)
    k = rng.choice((1, 2, 3, 16))
    groups = []
    for g in range(k if k < 16 else 1):
        dx = 0.0 if rng.random() < 0.5 else rng.uniform(-1.5, 1.5)
        idx = tuple(range(16)) if k == 16 else tuple(rng.sample(range(16), 2))
        groups.append((idx, x + g * dx, y, th + 0.01 * g))
    return groups


@pytest.mark.parametrize("compiled", [False, True])
@pytest.mark.parametrize("conv", [1.0, 0.268])
def test_raw_ranges_are_the_numpy_paths_integers(compiled, conv):
    if compiled:
        pytest.importorskip("numba")
    rng = random.Random(3)
    seen_min = seen_max = n = 0
    for name in ("paper", "obstacles", "corridor"):
        w = load_world(name)
        a = SonarRing(POSES, noise_sigma_m=0.02, dropout=0.05, seed=9, compiled=compiled)
        b = SonarRing(POSES, noise_sigma_m=0.02, dropout=0.05, seed=9, compiled=compiled)
        segs = w.segments
        lo = np.minimum(segs[:, 0:2].min(axis=0), segs[:, 2:4].min(axis=0)) - 1.0
        hi = np.maximum(segs[:, 0:2].max(axis=0), segs[:, 2:4].max(axis=0)) + 1.0
        for _ in range(150):
            groups = random_groups(rng, lo, hi)
            want = numpy_raw(a, w, groups, conv)
            got = b.raw_ranges(w, groups, conv)
            assert got == want
            assert all(type(v) is int for v in got)
            seen_min += got.count(round(100.0 / conv))
            seen_max += got.count(round(5000.0 / conv))
            n += len(got)
    assert n > 2000
    assert seen_min > 0  # the 0.1 m floor was exercised (noise pushes some below it)
    assert seen_max > 0  # and the 5 m ceiling (no echo, or a dropout)


def test_raw_ranges_without_noise_in_an_empty_world_and_with_no_firings():
    ring = SonarRing(POSES)
    assert ring.raw_ranges(World(), [((0, 8), 1.0, 2.0, 0.3)], 1.0) == [5000, 5000]
    assert ring.raw_ranges(load_world("paper"), [], 1.0) == []
    assert ring.raw_ranges(None, [((3,), 0.0, 0.0, 0.0)], 0.01) == [0xFFFF]  # capped


def test_near_view_is_near_and_near_edges():
    w = load_world("obstacles")
    rng = random.Random(1)
    for _ in range(200):
        x, y, r = rng.uniform(-2, 18), rng.uniform(-3, 8), rng.choice((5.2, 3.0))
        ks, kc, pts = w.near_view(x, y, r)
        ks2, kc2 = w.near(x, y, r)
        assert np.array_equal(ks, ks2)
        assert np.array_equal(kc, kc2)
        assert np.array_equal(pts, w.near_edges(x, y, r))
