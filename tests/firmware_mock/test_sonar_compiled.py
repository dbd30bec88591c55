"""The compiled ring caster (firmware_mock/sonar_compiled.py) gives the numpy ring's ranges to
1e-9 m, and the same whole millimetres a SIP carries, at thousands of poses (one transducer
to the whole ring per call, poses in one grid cell and spread over several) in every shipped
world and in generated family worlds; an empty world still reads max range."""

from __future__ import annotations

import math
import random
from pathlib import Path

import numpy as np
import pytest

from firmware_mock.sonar import SonarRing
from firmware_mock.world import World, load_world
from navfusion.worldgen import generate
from p2dx.params import model_params

pytest.importorskip("numba")

FAMILIES = ["corridor", "door", "trap", "room", "turn", "offset"]


def _worlds(tmp: Path) -> list[World]:
    out = [load_world(n) for n in ("paper", "obstacles", "corridor")]
    for fam in FAMILIES:
        out += [load_world(m.world_file) for m in generate(fam, 2, 1, tmp / fam)]
    return out


def _rings() -> tuple[SonarRing, SonarRing]:
    poses = model_params("p2dx").sonar_poses
    return SonarRing(poses, compiled=False), SonarRing(poses, compiled=True)


def test_the_ranges_and_the_millimetres_are_the_same(tmp_path):
    plain, fast = _rings()
    rng = random.Random(11)
    n = 0
    for w in _worlds(tmp_path):
        segs = w.segments
        lo = np.minimum(segs[:, 0:2].min(axis=0), segs[:, 2:4].min(axis=0))
        hi = np.maximum(segs[:, 0:2].max(axis=0), segs[:, 2:4].max(axis=0))
        for _ in range(120):
            x, y = rng.uniform(lo[0], hi[0]), rng.uniform(lo[1], hi[1])
            th = rng.uniform(-math.pi, math.pi)
            k = rng.choice((1, 2, 3, 16))
            groups = []
            for g in range(k if k < 16 else 1):  # a SIP's firings: a few poses 40 ms apart
                dx = 0.0 if rng.random() < 0.5 else rng.uniform(-1.5, 1.5)
                idx = tuple(range(16)) if k == 16 else tuple(rng.sample(range(16), 2))
                groups.append((idx, x + g * dx, y, th + 0.01 * g))
            a, b = plain.ranges(w, groups), fast.ranges(w, groups)
            np.testing.assert_allclose(b, a, rtol=0, atol=1e-9)
            assert np.array_equal(np.round(a * 1000.0), np.round(b * 1000.0))
            n += a.size
    assert n > 10000


def test_noise_is_drawn_the_same_and_an_empty_world_reads_max_range():
    poses = model_params("p2dx").sonar_poses
    w = load_world("paper")
    plain = SonarRing(poses, noise_sigma_m=0.01, dropout=0.1, seed=4, compiled=False)
    fast = SonarRing(poses, noise_sigma_m=0.01, dropout=0.1, seed=4, compiled=True)
    for t in range(50):
        g = [(tuple(range(t % 8, 16, 4)), 0.3 * t, 0.1 * t, 0.2 * t)]
        np.testing.assert_allclose(fast.ranges(w, g), plain.ranges(w, g), rtol=0, atol=1e-9)
    assert fast.ranges(World(), [((0, 1), 0.0, 0.0, 0.0)]).tolist() == [5.0, 5.0]


def test_the_simulator_sets_the_ring_from_the_switch(monkeypatch):
    from navfusion.mission_loader import load_mission
    from navfusion.sim import make_mock

    m = load_mission("navfusion/data/missions/paper.yaml")
    monkeypatch.setenv("NAVFUSION_KERNELS", "numba")
    mock = make_mock(m)
    assert mock.sonar.compiled
    assert mock.compiled  # the plain ticks' kernel
    assert mock.drive.compiled  # and the collision test's
    monkeypatch.setenv("NAVFUSION_KERNELS", "numpy")
    mock = make_mock(m)
    assert not mock.sonar.compiled
    assert not mock.compiled
    assert not mock.drive.compiled
