"""The centring figure's batched ray casts (navfusion.metrics._ray_hits_batch) give the
one-ray-at-a-time distances exactly, at random origins in shipped and generated worlds, in
batches larger and smaller than one."""

from __future__ import annotations

import math
import random

import numpy as np

from firmware_mock.world import load_world
from navfusion import metrics
from navfusion.worldgen import generate


def _one_ray(ox, oy, dx, dy, segs):  # the per-cycle form the batch replaced
    s = np.asarray(segs, float).reshape(-1, 4)
    ex, ey = s[:, 2] - s[:, 0], s[:, 3] - s[:, 1]
    qx, qy = s[:, 0] - ox, s[:, 1] - oy
    den = dx * ey - dy * ex
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (qx * ey - qy * ex) / den
        u = (qx * dy - qy * dx) / den
    ok = (np.abs(den) > 1e-12) & (t >= 0.0) & (u >= 0.0) & (u <= 1.0)
    return float(t[ok].min()) if ok.any() else math.inf


def test_batched_rays_equal_single_rays(tmp_path):
    worlds = [load_world("paper")] + [load_world(m.world_file) for f in ("corridor", "door")
                                      for m in generate(f, 1, 0, tmp_path / f)]
    rng = random.Random(1)
    hits = 0
    for w in worlds:
        segs = w.segments.tolist()
        n = metrics._RAY_BATCH + 37  # more than one batch
        ox = np.array([rng.uniform(-2, 20) for _ in range(n)])
        oy = np.array([rng.uniform(-5, 10) for _ in range(n)])
        for dx, dy in ((0.0, 1.0), (0.6, -0.8), (-1.0, 0.0)):
            got = metrics._ray_hits_batch(ox, oy, dx, dy, segs)
            want = [_one_ray(ox[i], oy[i], dx, dy, segs) for i in range(n)]
            assert got.tolist() == want
            hits += int(np.isfinite(got).sum())
    assert hits > 1000
