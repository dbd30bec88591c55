"""The mock's collision test, compiled: :func:`distance_to_world` is
:func:`p2dx.footprint.distance_to_world`, the same float, for
:meth:`firmware_mock.physics.Drive.clearance_at` (optional: numba, the ``fast`` extra).

The mock tests the footprint against the whole world each time its free-travel budget is
spent (every few dozen ticks near a wall). numpy does that in ~60 calls on arrays of a few
dozen elements (the footprint's 8 edges against every wall, and the corners against every
circle): ~0.3 ms, a fifth of the mock's cost in a sweep. Here the same element-wise
arithmetic runs as loops in two kernels, :func:`segments_distance` and
:func:`circles_distance`.

**The same float.** Each element is computed by the same operations in the same order as
p2dx.footprint's numpy expressions (``np.sum`` over a pair is ``a0 + a1``; ``np.clip``,
``np.minimum`` and ``np.min`` select; ``math.hypot`` is the C library's ``hypot``, as
``np.hypot``), and the minimum of the same values is the same value. The one numpy step that
goes through BLAS, the point-in-polygon test (``inside``: a matrix product, whose summation
order and fused multiply-adds are the library's), is not redone here: where a point lies
within the body's reach it stays numpy's own call, on the same arrays; elsewhere it is False
whatever its rounding (:data:`_MARGIN_M`) and is skipped.
``tests/firmware_mock/test_clearance_compiled.py`` compares both at thousands of poses in
shipped and generated worlds, in contact and clear.
"""

from __future__ import annotations

import math

import numpy as np

from p2dx.footprint import Footprint, _to_local, distance_to_points, inside

# the same stand-in as navfusion/jit.py, kept here: firmware_mock imports p2dx only
try:  # the extra: pip install -e '.[fast]'
    from numba import njit

    AVAILABLE = True
except ImportError:  # pragma: no cover - exercised where numba is absent
    AVAILABLE = False

    def njit(*args, **kwargs):  # type: ignore[no-redef]
        def wrap(f):
            return f
        return wrap if not args or not callable(args[0]) else args[0]


@njit(cache=True)
def _pt_seg(p0: float, p1: float, a0: float, a1: float, b0: float, b1: float) -> float:
    """footprint._seg_seg_dist's ``pt_seg`` for one point and one segment (m)."""
    e0 = b0 - a0
    e1 = b1 - a1
    l2 = e0 * e0 + e1 * e1
    if not l2 >= 1e-18:  # np.maximum(l2, 1e-18)
        l2 = 1e-18
    u = ((p0 - a0) * e0 + (p1 - a1) * e1) / l2
    u = min(max(u, 0.0), 1.0)  # np.clip
    return math.hypot(p0 - (a0 + u * e0), p1 - (a1 + u * e1))


@njit(cache=True)
def _cross(o0: float, o1: float, p0: float, p1: float, q0: float, q1: float) -> float:
    return (p0 - o0) * (q1 - o1) - (p1 - o1) * (q0 - o0)


@njit(cache=True)
def segments_distance(vertices: np.ndarray, x: float, y: float, c: float, s: float,
                      segs: np.ndarray, reach: float) -> tuple[float, bool]:
    """``np.min(_seg_seg_dist(...))`` of :func:`p2dx.footprint.distance_to_segments`: the
    smallest distance (m) between the footprint's edges placed at (x, y) with heading cosine
    ``c`` and sine ``s``, and the (N, 4) segments (0 where they cross); and whether a
    segment's start point lies within ``reach`` (m) of (x, y) (else none is inside the body)."""
    k = vertices.shape[0]
    cx = np.empty(k)
    cy = np.empty(k)
    for i in range(k):  # footprint.placed
        cx[i] = x + c * vertices[i, 0] - s * vertices[i, 1]
        cy[i] = y + s * vertices[i, 0] + c * vertices[i, 1]
    best = np.inf
    for i in range(k):
        j = (i + 1) % k  # np.roll(corners, -1)
        a00, a01, a10, a11 = cx[i], cy[i], cx[j], cy[j]
        for n in range(segs.shape[0]):
            b00, b01, b10, b11 = segs[n, 0], segs[n, 1], segs[n, 2], segs[n, 3]
            d = min(min(_pt_seg(a00, a01, b00, b01, b10, b11),
                        _pt_seg(a10, a11, b00, b01, b10, b11)),
                    min(_pt_seg(b00, b01, a00, a01, a10, a11),
                        _pt_seg(b10, b11, a00, a01, a10, a11)))
            d1 = _cross(a00, a01, a10, a11, b00, b01)
            d2 = _cross(a00, a01, a10, a11, b10, b11)
            d3 = _cross(b00, b01, b10, b11, a00, a01)
            d4 = _cross(b00, b01, b10, b11, a10, a11)
            if d1 * d2 <= 0.0 and d3 * d4 <= 0.0 and (d1 != d2 or d3 != d4):
                d = 0.0
            if d < best:
                best = d
    near = False
    for n in range(segs.shape[0]):
        if math.hypot(segs[n, 0] - x, segs[n, 1] - y) <= reach:
            near = True
    return best, near


@njit(cache=True)
def circles_distance(vertices: np.ndarray, x: float, y: float, c: float, s: float,
                     circ: np.ndarray, reach: float) -> tuple[float, bool]:
    """``np.min(distance_to_points(...) - r)`` of :func:`p2dx.footprint.distance_to_world`
    for the (M, 3) circles, without its ``inside`` test; and whether a centre lies within
    ``reach`` (m) of (x, y) (else none is inside the body and that test changes nothing)."""
    k = vertices.shape[0]
    best = np.inf
    near = False
    for m in range(circ.shape[0]):
        dx = circ[m, 0] - x  # footprint._to_local
        dy = circ[m, 1] - y
        q0 = c * dx + s * dy
        q1 = -s * dx + c * dy
        if math.hypot(dx, dy) <= reach:
            near = True
        dist = np.inf
        for i in range(k):
            j = (i + 1) % k
            v00, v01 = vertices[i, 0], vertices[i, 1]
            e0 = vertices[j, 0] - v00
            e1 = vertices[j, 1] - v01
            l2 = e0 * e0 + e1 * e1
            u = ((q0 - v00) * e0 + (q1 - v01) * e1) / l2
            u = min(max(u, 0.0), 1.0)
            d = math.hypot(q0 - (v00 + u * e0), q1 - (v01 + u * e1))
            if d < dist:
                dist = d
        d = dist - circ[m, 2]
        if d < best:
            best = d
    return best, near


_MARGIN_M = 1e-6
"""Beyond ``r_max + _MARGIN_M`` of the axle a point is outside the body by more than
``inside``'s 1e-12 m tolerance (the distance to a convex polygon bounds its half-space
excess from below: ``Footprint.h_ratio``), so the test is False there whatever its rounding."""


def distance_to_world(fp: Footprint, x: float, y: float, theta: float, segments: np.ndarray,
                      circles: np.ndarray) -> float:
    """:func:`p2dx.footprint.distance_to_world` (m), the same float, step for step; numpy's
    own ``inside`` test runs only where a point lies within the body's reach."""
    c, s = math.cos(theta), math.sin(theta)
    reach = fp.r_max + _MARGIN_M
    segs = np.asarray(segments, dtype=float).reshape(-1, 4)
    if len(segs) == 0:
        d = math.inf
    else:
        d, near = segments_distance(fp.vertices, x, y, c, s, segs, reach)
        if d > 0.0 and near and np.any(inside(fp, _to_local(segs[:, 0:2], x, y, theta))):
            d = 0.0
    circ = np.asarray(circles, dtype=float).reshape(-1, 3)
    if len(circ):
        dc, near = circles_distance(fp.vertices, x, y, c, s, circ, reach)
        if near:  # a centre within reach: numpy's own computation, inside test and all
            dc = float(np.min(distance_to_points(fp, x, y, theta, circ[:, 0:2]) - circ[:, 2]))
        d = min(d, max(dc, 0.0))
    return d
