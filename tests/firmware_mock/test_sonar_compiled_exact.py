"""The compiled ring caster's shortcuts (firmware_mock/sonar_compiled.py: only the packed
entries ``World._pack`` can set, the edge points' range tested before their bearing) give the
full 8-term kernel's ranges bit for bit: the reference below is that kernel as it was, line
for line, compiled by numba the same way (no fastmath)."""

from __future__ import annotations

import math
import random
from pathlib import Path

import numpy as np
import pytest

from firmware_mock.sonar import EDGE_CANDIDATES, SonarRing
from firmware_mock.world import World, _pack, load_world
from navfusion.worldgen import generate
from p2dx.params import model_params

pytest.importorskip("numba")

from firmware_mock import sonar_compiled  # noqa: E402  (numba needed)
from firmware_mock.sonar_compiled import _row as _row_into  # noqa: E402
from p2dx.jit import njit  # noqa: E402


@njit(cache=False)
def _cast_ref(row: np.ndarray, ks: np.ndarray, kc: np.ndarray) -> float:
    """The kernel's ray cast with every one of the 8 terms of each sum."""
    best = np.inf
    ns = ks.shape[0] // 3
    for k in range(ns):
        den = 0.0
        tn = 0.0
        un = 0.0
        for q in range(8):
            den += ks[k, q] * row[q]
            tn += ks[ns + k, q] * row[q]
            un += ks[2 * ns + k, q] * row[q]
        if not abs(den) > 1e-12:
            continue
        t = tn / den
        u = un / den
        m = min(t, u, 1.0 - u)
        if m >= 0.0 and t < best:
            best = t
    nc = kc.shape[0] // 2
    for k in range(nc):
        b = 0.0
        c = 0.0
        for q in range(8):
            b += kc[k, q] * row[q]
            c += kc[nc + k, q] * row[q]
        t1 = 0.0 if c <= 0.0 else -(math.sqrt(b * b - c) + b) if b * b - c >= 0.0 else -1.0
        if t1 >= 0.0 and t1 < best:
            best = t1
    return best


def _row(ox: float, oy: float, ux: float, uy: float) -> np.ndarray:
    return np.array([ux, uy, ox, oy, ox * uy - oy * ux, ox * ux + oy * uy, ox * ox + oy * oy,
                     1.0])


@njit(cache=False)
def _cast_firings_ref(poses, sonar, px, py, ph, offsets, ks, kc, pts, max_range, half_beam,
                      edge_candidates):
    """cast_firings as it was: every edge point's bearing computed, then tested."""
    nf = poses.shape[0]
    out = np.empty(nf)
    row = np.empty(8)
    nk = pts.shape[0]
    rs = np.empty(nk)
    angs = np.empty(nk)
    for f in range(nf):
        x, y, th = poses[f, 0], poses[f, 1], poses[f, 2]
        c, s = math.cos(th), math.sin(th)
        i = sonar[f]
        ox = x + c * px[i] - s * py[i]
        oy = y + s * px[i] + c * py[i]
        best = np.inf
        for a in range(offsets.size):
            ang = ph[i] + offsets[a]
            u, v = math.cos(ang), math.sin(ang)
            _row_into(ox, oy, c * u - s * v, s * u + c * v, row)
            t = _cast_ref(row, ks, kc)
            if t < best:
                best = t
        if best > max_range:
            best = np.inf
        head = th + ph[i]
        nc = 0
        for e in range(nk):
            dx = pts[e, 0] - ox
            dy = pts[e, 1] - oy
            r = math.hypot(dx, dy) - pts[e, 2]
            bearing = math.atan2(dy, dx) - head
            bearing = (bearing + math.pi) % (2.0 * math.pi) - math.pi
            if abs(bearing) <= half_beam and r < best and r > 0.0:
                rs[nc] = r
                angs[nc] = math.atan2(dy, dx)
                nc += 1
        for q in range(min(nc, edge_candidates)):
            e = q
            for z in range(q + 1, nc):
                if rs[z] < rs[e]:
                    e = z
            rs[q], rs[e] = rs[e], rs[q]
            angs[q], angs[e] = angs[e], angs[q]
            r = rs[q]
            _row_into(ox, oy, math.cos(angs[q]), math.sin(angs[q]), row)
            hit = _cast_ref(row, ks, kc)
            if hit > max_range:
                hit = np.inf
            if hit >= r - 1e-3 and r < best:
                best = r
        out[f] = best
    return out


def _same(a: float, b: float) -> bool:
    return a == b or (math.isinf(a) and math.isinf(b))


def test_the_sparse_ray_cast_is_the_full_sum_bit_for_bit():
    rng = random.Random(3)
    # random walls and posts, some axis-aligned (exact zeros in the packed rows), some rays
    # starting on a wall's line or inside a post
    segs = [[rng.uniform(-4, 4) for _ in range(4)] for _ in range(25)]
    segs += [[x, -3.0, x, 3.0] for x in (-2.0, 0.0, 1.5)] + [[-3.0, 1.0, 3.0, 1.0]]
    circles = [[rng.uniform(-3, 3), rng.uniform(-3, 3), rng.uniform(0.05, 0.5)]
               for _ in range(8)]
    ks, kc = _pack(np.array(segs), np.array(circles))
    n = 0
    for _ in range(3000):
        ox = rng.choice((0.0, 1.5, rng.uniform(-4, 4)))
        oy = rng.choice((1.0, rng.uniform(-4, 4)))
        a = rng.choice((0.0, math.pi / 2, rng.uniform(-math.pi, math.pi)))
        row = _row(ox, oy, math.cos(a), math.sin(a))
        got = sonar_compiled._cast(row, ks, kc)
        want = _cast_ref(row, ks, kc)
        assert _same(got, want), (row, got, want)
        n += math.isfinite(want)
    assert n > 2000  # most rays hit something: the comparisons are of real distances


@pytest.mark.parametrize("count", [1, 2, 6, 16])
def test_the_firings_are_the_full_kernels_bit_for_bit(tmp_path: Path, count: int):
    ring = SonarRing(model_params("p2dx").sonar_poses, compiled=True)
    worlds = [load_world(n) for n in ("paper", "obstacles")]
    worlds += [load_world(m.world_file) for fam in ("door", "trap", "room")
               for m in generate(fam, 1, 2, tmp_path / fam)]
    rng = random.Random(count)
    n = 0
    for w in worlds:
        lo = w.segments[:, 0:2].min(axis=0)
        hi = w.segments[:, 0:2].max(axis=0)
        for _ in range(25):
            x, y = rng.uniform(lo[0], hi[0]), rng.uniform(lo[1], hi[1])
            th = rng.uniform(-math.pi, math.pi)
            sonar = rng.sample(range(16), count)
            poses = [(x + 0.01 * k, y, th + 0.01 * k) for k in range(count)]
            for ks, kc, pts in (w.near_view(x, y, ring.max_range_m + ring.reach_m),
                                (w._k_seg, w._k_circ, w.edge_points)):
                args = (np.array(poses), np.array(sonar, dtype=np.int64), ring._px, ring._py,
                        ring._ph, ring._offsets, ks, kc, pts, ring.max_range_m,
                        ring.beam_width_rad / 2, EDGE_CANDIDATES)
                got = sonar_compiled.cast_firings(*args).tolist()
                want = _cast_firings_ref(*args).tolist()
                assert all(_same(a, b) for a, b in zip(got, want, strict=True)), (got, want)
                n += sum(math.isfinite(v) for v in want)
    assert n > 100


def test_an_empty_pack_reads_no_echo():
    ks, kc = _pack(np.zeros((0, 4)), np.zeros((0, 3)))
    assert sonar_compiled._cast(_row(0.0, 0.0, 1.0, 0.0), ks, kc) == math.inf
    assert World().segments.shape[0] == 0
