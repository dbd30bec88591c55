"""The sonar ring's culled batch (rays and edge echoes) equals the plain-Python caster on
random poses in every shipped world and in generated door and corridor worlds (1 mm)."""

from __future__ import annotations

import math
import random
from pathlib import Path

import numpy as np
import pytest

from firmware_mock import MockRobot
from firmware_mock.sonar import BEAM_RAYS, BEAM_WIDTH_RAD
from firmware_mock.world import load_world
from navfusion.worldgen import generate
from tests.firmware_mock.test_fast_paths import ref_edge_echo, ref_ray

WORLDS = ["paper", "obstacles", "corridor", "door", "corridor-family", "trap"]


def _world(name: str, tmp: Path):
    if name in ("paper", "obstacles", "corridor"):
        return load_world(name)
    fam = name.split("-")[0]
    return load_world(generate(fam, 1, 0, tmp)[0].world_file)


@pytest.mark.parametrize("name", WORLDS)
def test_ring_ranges_equal_the_plain_caster(name, tmp_path):
    world = _world(name, tmp_path)
    robot = MockRobot(world)
    w, ring = robot.world, robot.sonar
    offs = np.linspace(-BEAM_WIDTH_RAD / 2, BEAM_WIDTH_RAD / 2, BEAM_RAYS)
    segs = w.segments
    lo = np.minimum(segs[:, 0:2].min(axis=0), segs[:, 2:4].min(axis=0))
    hi = np.maximum(segs[:, 0:2].max(axis=0), segs[:, 2:4].max(axis=0))
    rng = random.Random(3)
    for _ in range(25):
        x, y = rng.uniform(lo[0], hi[0]), rng.uniform(lo[1], hi[1])
        th = rng.uniform(-math.pi, math.pi)
        got = ring.measure(w, [(i, x, y, th) for i in range(ring.count)])
        for i, p in enumerate(ring.poses):
            ox = x + math.cos(th) * p.x_m - math.sin(th) * p.y_m
            oy = y + math.sin(th) * p.x_m + math.cos(th) * p.y_m
            e = min(ref_ray(w, ox, oy, th + p.heading_rad + o) for o in offs)
            e = min(e, ref_edge_echo(w, ox, oy, th + p.heading_rad, BEAM_WIDTH_RAD / 2))
            e = min(max(e, ring.min_range_m), ring.max_range_m)
            assert got[i] == pytest.approx(e, abs=1e-3), (name, x, y, th, i)
