"""Compiled footprint-to-world distances (optional: numba, the project's ``fast`` extra):
the twins of :func:`p2dx.footprint.distance_to_world` (one pose: the mock's collision test)
and of the minimum of :func:`p2dx.footprint.distances_to_world` (a run's poses: the
summary's ``min_clearance_m``). Units: m, rad.

The numpy functions evaluate every (body edge, segment) and (body edge, circle) pair in
broadcast temporaries: ~30 numpy calls per pose (~40 us) for the mock, ~10-30 ms for a run's
~1 000 poses in the summary. These kernels walk the same pairs in loops and skip the ones
that cannot hold the minimum. The caller picks them (the simulator and the summary follow
``navfusion.kernels.use_compiled``; p2dx itself never reads the switch).

**Same distances, bit for bit.** A distance is the minimum of a set of candidates: each
(edge, segment) pair's distance (0 where they cross), 0 where a segment's first end lies
inside the body, each circle's ``max(d - r, 0)``; over poses, the minimum of the poses'
values. Each candidate is computed here with the numpy path's float64 arithmetic in its order,
from the caller's cos and sin of the heading (``math``'s for one pose as
:func:`~p2dx.footprint.distance_to_world` takes them, numpy's on the batched path's slices
for many); ``hypot`` is the C library's in both; numba compiles without ``fastmath`` (no
reassociation, no fused multiply-add); and a minimum does not depend on the order it is taken
in. A segment (circle) is skipped only when its distance from the axle centre, less the swing
radius (and the radius), exceeds the smallest candidate so far by more than
:data:`SKIP_MARGIN_M`: every candidate it holds is then larger (a body point is at most the
swing radius from the centre; the margin dwarfs the rounding of either), so the minimum is
the same. The inside test sums its two products where numpy's matrix product may fuse them
(on this machine the two sums differ in the last bit for about one point in six): a point
whose test lies within :data:`INSIDE_MARGIN_M` of an edge's bound, where that could decide
it, makes the kernels answer ``-1``, and so does a number that is not finite; the caller then
takes the numpy path. ``tests/sweep/test_sw_footprint_compiled.py`` compares both, pose by
pose and over runs' tracks, in random and generated worlds, and on a point on the body's edge.

Import :data:`AVAILABLE` to know whether numba is installed.
"""

from __future__ import annotations

import math

import numpy as np

from p2dx import footprint as numpy_path
from p2dx.footprint import Footprint
from p2dx.jit import AVAILABLE, njit  # noqa: F401 (AVAILABLE: for callers)

SKIP_MARGIN_M = 1e-9
"""How much more than the smallest candidate so far (m) a pair's lower bound must be for the
pair to be skipped (the rounding of coordinates of tens of metres is ~1e-14 m)."""

INSIDE_MARGIN_M = 1e-9
"""A point whose inside test lies this near an edge's bound (m) is left to numpy (the kernels
answer -1): numpy's matrix product may round the test's sum either way there."""


@njit(cache=True)
def _pt_seg(px: float, py: float, ax: float, ay: float, bx: float, by: float) -> float:
    """p2dx.footprint's ``pt_seg``: distance (m) from (px, py) to the segment a-b."""
    ex = bx - ax
    ey = by - ay
    l2 = ex * ex + ey * ey
    if l2 < 1e-18:  # np.maximum(l2, 1e-18)
        l2 = 1e-18
    u = ((px - ax) * ex + (py - ay) * ey) / l2
    if u < 0.0:  # np.clip(u, 0, 1)
        u = 0.0
    elif u > 1.0:
        u = 1.0
    return math.hypot(px - (ax + u * ex), py - (ay + u * ey))


@njit(cache=True)
def _finite(a: np.ndarray) -> bool:
    for v in a.flat:
        if not (v - v == 0.0):
            return False
    return True


@njit(cache=True)
def _inside(lx: float, ly: float, normals: np.ndarray, offsets: np.ndarray) -> int:
    """p2dx.footprint's ``inside`` for one robot-frame point (m): 1 inside, 0 outside, -1
    where a test within :data:`INSIDE_MARGIN_M` of an edge's bound could decide it (numpy's
    matrix product may round that sum to either side)."""
    for k in range(normals.shape[0]):
        side = lx * normals[k, 0] + ly * normals[k, 1]
        lim = offsets[k] + 1e-12
        if abs(side - lim) <= INSIDE_MARGIN_M:
            return -1
        if not (side <= lim):
            return 0
    return 1


@njit(cache=True)
def _pose_min(verts: np.ndarray, normals: np.ndarray, offsets: np.ndarray, r_max: float,
              x: float, y: float, c: float, s: float, segs: np.ndarray, circs: np.ndarray,
              best: float, cx: np.ndarray, cy: np.ndarray) -> float:
    """min(``best``, the footprint's distance at the pose (x, y; c, s = cos, sin of the
    heading) to the segments and circles); ``cx``, ``cy``: (K,) scratch for the corners."""
    k_n = verts.shape[0]
    for k in range(k_n):  # placed(): x + c vx - s vy, y + s vx + c vy
        cx[k] = x + c * verts[k, 0] - s * verts[k, 1]
        cy[k] = y + s * verts[k, 0] + c * verts[k, 1]
    inside_any = False
    for j in range(segs.shape[0]):
        b0x = segs[j, 0]
        b0y = segs[j, 1]
        b1x = segs[j, 2]
        b1y = segs[j, 3]
        if _pt_seg(x, y, b0x, b0y, b1x, b1y) - r_max > best + SKIP_MARGIN_M:
            continue
        for k in range(k_n):
            k1 = k + 1 if k + 1 < k_n else 0
            a0x = cx[k]
            a0y = cy[k]
            a1x = cx[k1]
            a1y = cy[k1]
            d1 = (a1x - a0x) * (b0y - a0y) - (a1y - a0y) * (b0x - a0x)
            d2 = (a1x - a0x) * (b1y - a0y) - (a1y - a0y) * (b1x - a0x)
            d3 = (b1x - b0x) * (a0y - b0y) - (b1y - b0y) * (a0x - b0x)
            d4 = (b1x - b0x) * (a1y - b0y) - (b1y - b0y) * (a1x - b0x)
            if d1 * d2 <= 0.0 and d3 * d4 <= 0.0 and (d1 != d2 or d3 != d4):
                v = 0.0
            else:
                v = min(min(_pt_seg(a0x, a0y, b0x, b0y, b1x, b1y),
                            _pt_seg(a1x, a1y, b0x, b0y, b1x, b1y)),
                        min(_pt_seg(b0x, b0y, a0x, a0y, a1x, a1y),
                            _pt_seg(b1x, b1y, a0x, a0y, a1x, a1y)))
            if v < best:
                best = v
        if not inside_any:  # the segment's first end inside the body (_to_local)
            dx = b0x - x
            dy = b0y - y
            got = _inside(c * dx + s * dy, -s * dx + c * dy, normals, offsets)
            if got < 0:
                return -1.0  # left to numpy
            inside_any = got == 1
    if inside_any and 0.0 < best:
        best = 0.0
    for m in range(circs.shape[0]):
        ox = circs[m, 0]
        oy = circs[m, 1]
        r = circs[m, 2]
        if math.hypot(ox - x, oy - y) - r_max - r > best + SKIP_MARGIN_M:
            continue
        dx = ox - x
        dy = oy - y
        lx = c * dx + s * dy
        ly = -s * dx + c * dy
        got = _inside(lx, ly, normals, offsets)
        if got < 0:
            return -1.0  # left to numpy
        inside = got == 1
        dp = math.inf
        for k in range(k_n):
            k1 = k + 1 if k + 1 < k_n else 0
            ex = verts[k1, 0] - verts[k, 0]
            ey = verts[k1, 1] - verts[k, 1]
            u = ((lx - verts[k, 0]) * ex + (ly - verts[k, 1]) * ey) / (ex * ex + ey * ey)
            if u < 0.0:
                u = 0.0
            elif u > 1.0:
                u = 1.0
            dk = math.hypot(lx - (verts[k, 0] + u * ex), ly - (verts[k, 1] + u * ey))
            if dk < dp:
                dp = dk
        v = (0.0 if inside else dp) - r
        if v < 0.0:
            v = 0.0
        if v < best:
            best = v
    return best


@njit(cache=True)
def min_clearance(verts: np.ndarray, normals: np.ndarray, offsets: np.ndarray,
                  r_max: float, xy: np.ndarray, cs: np.ndarray, segs: np.ndarray,
                  circs: np.ndarray) -> float:
    """The smallest footprint-to-world distance (m) over the poses; inf without obstacles;
    -1 if a number is not finite.

    Args:
        verts, normals, offsets: the footprint's (K, 2) vertices, (K, 2) outward normals and
            (K,) offsets (:class:`p2dx.footprint.Footprint`, m).
        r_max: its swing radius (m).
        xy: (P, 2) pose positions (m); cs: (P, 2) cos and sin of the headings.
        segs: (N, 4) segments (m); circs: (M, 3) circles (cx, cy, r; m).
    """
    if not (_finite(xy) and _finite(cs) and _finite(segs) and _finite(circs)):
        return -1.0
    cx = np.empty(verts.shape[0])
    cy = np.empty(verts.shape[0])
    best = math.inf
    for p in range(xy.shape[0]):
        best = _pose_min(verts, normals, offsets, r_max, xy[p, 0], xy[p, 1], cs[p, 0],
                         cs[p, 1], segs, circs, best, cx, cy)
        if best < 0.0:
            return -1.0
    return best


@njit(cache=True)
def one_pose(verts: np.ndarray, normals: np.ndarray, offsets: np.ndarray, r_max: float,
             x: float, y: float, c: float, s: float, segs: np.ndarray,
             circs: np.ndarray) -> float:
    """The footprint's distance (m) at one pose (x m, y m; c, s: cos and sin of the heading)
    to (N, 4) segments and (M, 3) circles; inf without obstacles; -1 if a number is not
    finite."""
    if not (x - x == 0.0 and y - y == 0.0 and c - c == 0.0 and s - s == 0.0
            and _finite(segs) and _finite(circs)):
        return -1.0
    return _pose_min(verts, normals, offsets, r_max, x, y, c, s, segs, circs, math.inf,
                     np.empty(verts.shape[0]), np.empty(verts.shape[0]))


def distance_to_world(fp: Footprint, x: float, y: float, theta: float, segments: np.ndarray,
                      circles: np.ndarray) -> float:
    """:func:`p2dx.footprint.distance_to_world` (m), compiled: the same value."""
    segs = np.asarray(segments, dtype=float).reshape(-1, 4)
    circs = np.asarray(circles, dtype=float).reshape(-1, 3)
    d = one_pose(fp.vertices, fp.normals, fp.offsets, fp.r_max, x, y, math.cos(theta),
                 math.sin(theta), segs, circs)
    if d < 0.0:
        return numpy_path.distance_to_world(fp, x, y, theta, segs, circs)
    return d


def min_distance_to_world(fp: Footprint, poses: np.ndarray, segments: np.ndarray,
                          circles: np.ndarray, chunk: int = 256) -> float:
    """``distances_to_world(fp, poses, segments, circles).min()`` (m; inf for no pose or no
    obstacle), compiled: the same value. The headings' cos and sin are numpy's on the numpy
    path's slices (``chunk``: :func:`p2dx.footprint.distances_to_world`'s)."""
    ps = np.asarray(poses, dtype=float).reshape(-1, 3)
    segs = np.ascontiguousarray(segments, dtype=float).reshape(-1, 4)
    circs = np.ascontiguousarray(circles, dtype=float).reshape(-1, 3)
    cs = np.empty((len(ps), 2))
    for k in range(0, len(ps), chunk):
        th = ps[k:k + chunk][:, 2]
        cs[k:k + chunk, 0] = np.cos(th)
        cs[k:k + chunk, 1] = np.sin(th)
    d = min_clearance(fp.vertices, fp.normals, fp.offsets, fp.r_max,
                      np.ascontiguousarray(ps[:, 0:2]), cs, segs, circs)
    if d < 0.0:
        out = numpy_path.distances_to_world(fp, ps, segs, circs)
        return float(out.min()) if len(out) else math.inf
    return float(d)
