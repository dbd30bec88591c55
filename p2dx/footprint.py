"""The robot's footprint polygon and exact distances to it (pure geometry, numpy; metres, rad).

One source for the mock's collisions, the telemetry's clearance figures and the safety filter.

Shape (ARIA's robot parameters, ``p2dx/data/models.json``): the body spans ``RobotLengthFront``
ahead of and ``RobotLengthRear`` behind the wheel axle (the pose's origin), ``RobotWidth`` across,
with its four corners cut as ARIA's octagon: ``RobotDiagonal`` is the half-width (m from the
centre line) at which the front and rear faces end and the 45 deg chamfers begin. For a P2DX:
x in [-0.301, 0.210] m, y in [-0.2125, 0.2125] m, faces |y| <= 0.120 m, chamfers 0.0925 m deep.
Convex, vertices counter-clockwise, starting at the front-right end of the front face.

Distances are Euclidean between the polygon (a closed, filled region) and points, segments or
circles; 0 when they overlap.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from p2dx.params import ModelParams


@dataclass(frozen=True)
class Footprint:
    """A convex footprint in the robot frame (x forward, y left, origin on the wheel axle).

    Attributes:
        vertices: (K, 2) corners (m), counter-clockwise.
        normals: (K, 2) outward unit normal of edge k (from vertex k to k+1).
        offsets: (K,) so that the polygon is {p : normals @ p <= offsets} (m).
        r_max: largest distance (m) of a corner from the axle centre (the swing radius).
        symmetric: the polygon is its own mirror image about the x axis.
        h_ratio: lower bound on (halfspace distance) / (Euclidean distance) for points outside:
            cos(largest exterior angle / 2) (0.924 for an octagon of 45 deg chamfers).
    """

    vertices: np.ndarray
    normals: np.ndarray
    offsets: np.ndarray
    r_max: float
    symmetric: bool = False
    h_ratio: float = 1.0

    def to_list(self) -> list[list[float]]:
        """Vertices as a JSON-ready [[x, y], ...] list (m)."""
        return [[float(x), float(y)] for x, y in self.vertices]


def octagon(front_m: float, rear_m: float, width_m: float, diagonal_m: float) -> Footprint:
    """ARIA's octagon: faces |y| <= ``diagonal_m`` at x = front / -rear, 45 deg chamfers (m).

    ``diagonal_m`` >= half the width gives a rectangle (chamfers of zero length are dropped).
    """
    if not (front_m > 0 and rear_m > 0 and width_m > 0 and diagonal_m > 0):
        raise ValueError("footprint dimensions must be positive")
    hw = width_m / 2.0
    d = min(diagonal_m, hw)
    c = hw - d  # chamfer depth along x
    if c >= min(front_m, rear_m):
        raise ValueError("footprint chamfers deeper than the body")
    pts = [
        (front_m, -d), (front_m, d), (front_m - c, hw), (-rear_m + c, hw),
        (-rear_m, d), (-rear_m, -d), (-rear_m + c, -hw), (front_m - c, -hw),
    ]
    uniq: list[tuple[float, float]] = []
    for p in pts:
        if not uniq or math.dist(p, uniq[-1]) > 1e-12:
            uniq.append(p)
    if math.dist(uniq[0], uniq[-1]) <= 1e-12:
        uniq.pop()
    return polygon(np.array(uniq, dtype=float))


def polygon(vertices: np.ndarray) -> Footprint:
    """A :class:`Footprint` from (K, 2) convex counter-clockwise vertices (m)."""
    v = np.asarray(vertices, dtype=float).reshape(-1, 2)
    e = np.roll(v, -1, axis=0) - v
    n = np.stack([e[:, 1], -e[:, 0]], axis=1)
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    off = np.einsum("ij,ij->i", n, v)
    if np.any(np.einsum("ij,kj->ik", n, v) - off[:, None] > 1e-9):
        raise ValueError("footprint must be convex and counter-clockwise")
    mirror = v * np.array([1.0, -1.0])
    sym = all(float(np.min(np.hypot(*(v - m).T))) < 1e-9 for m in mirror)
    turn = np.arccos(np.clip(np.einsum("ij,ij->i", n, np.roll(n, -1, axis=0)), -1.0, 1.0))
    ratio = float(np.cos(0.5 * np.max(turn)))
    return Footprint(v, n, off, float(np.max(np.hypot(v[:, 0], v[:, 1]))), sym, ratio)


def footprint(params: ModelParams) -> Footprint:
    """The model's footprint (RobotLengthFront/Rear, RobotWidth, RobotDiagonal)."""
    return octagon(
        params.robot_length_front_m, params.robot_length_rear_m, params.robot_width_m,
        params.robot_diagonal_m,
    )


def placed(fp: Footprint, x: float, y: float, theta: float) -> np.ndarray:
    """The footprint's corners (K, 2) in the world frame for the pose (x m, y m, theta rad)."""
    c, s = math.cos(theta), math.sin(theta)
    v = fp.vertices
    return np.stack([x + c * v[:, 0] - s * v[:, 1], y + s * v[:, 0] + c * v[:, 1]], axis=1)


def _seg_seg_dist(a0: np.ndarray, a1: np.ndarray, b0: np.ndarray, b1: np.ndarray) -> np.ndarray:
    """Distances between segment sets broadcast against each other ((..., 2) endpoints)."""

    def pt_seg(p: np.ndarray, s0: np.ndarray, s1: np.ndarray) -> np.ndarray:
        e = s1 - s0
        l2 = np.maximum(np.sum(e * e, axis=-1), 1e-18)
        u = np.clip(np.sum((p - s0) * e, axis=-1) / l2, 0.0, 1.0)
        q = s0 + u[..., None] * e
        return np.hypot(p[..., 0] - q[..., 0], p[..., 1] - q[..., 1])

    d = np.minimum(
        np.minimum(pt_seg(a0, b0, b1), pt_seg(a1, b0, b1)),
        np.minimum(pt_seg(b0, a0, a1), pt_seg(b1, a0, a1)),
    )

    def cross(o: np.ndarray, p: np.ndarray, q: np.ndarray) -> np.ndarray:
        return (p[..., 0] - o[..., 0]) * (q[..., 1] - o[..., 1]) - (
            p[..., 1] - o[..., 1]
        ) * (q[..., 0] - o[..., 0])

    d1, d2 = cross(a0, a1, b0), cross(a0, a1, b1)
    d3, d4 = cross(b0, b1, a0), cross(b0, b1, a1)
    crossing = (d1 * d2 <= 0.0) & (d3 * d4 <= 0.0) & ((d1 != d2) | (d3 != d4))
    return np.where(crossing, 0.0, d)


def inside(fp: Footprint, pts: np.ndarray) -> np.ndarray:
    """True where robot-frame points (..., 2) lie in the closed polygon."""
    p = np.asarray(pts, dtype=float)
    return np.all(p @ fp.normals.T <= fp.offsets + 1e-12, axis=-1)


def distance_to_segments(
    fp: Footprint, x: float, y: float, theta: float, segments: np.ndarray
) -> float:
    """Smallest distance (m) from the placed footprint to (N, 4) world segments; inf if none."""
    segs = np.asarray(segments, dtype=float).reshape(-1, 4)
    if len(segs) == 0:
        return math.inf
    corners = placed(fp, x, y, theta)
    a0 = corners[:, None, :]
    a1 = np.roll(corners, -1, axis=0)[:, None, :]
    b0 = segs[None, :, 0:2]
    b1 = segs[None, :, 2:4]
    d = float(np.min(_seg_seg_dist(a0, a1, b0, b1)))
    if d > 0.0:
        # a segment entirely inside the body touches no edge
        local = _to_local(segs[:, 0:2], x, y, theta)
        if np.any(inside(fp, local)):
            return 0.0
    return d


def _to_local(pts: np.ndarray, x: float, y: float, theta: float) -> np.ndarray:
    c, s = math.cos(theta), math.sin(theta)
    dx, dy = pts[:, 0] - x, pts[:, 1] - y
    return np.stack([c * dx + s * dy, -s * dx + c * dy], axis=1)


def distance_to_points(
    fp: Footprint, x: float, y: float, theta: float, pts: np.ndarray
) -> np.ndarray:
    """Distance (m) from the placed footprint to each world point of (N, 2); 0 inside."""
    p = np.asarray(pts, dtype=float).reshape(-1, 2)
    if len(p) == 0:
        return np.zeros(0)
    local = _to_local(p, x, y, theta)
    v0 = fp.vertices[None, :, :]
    v1 = np.roll(fp.vertices, -1, axis=0)[None, :, :]
    e = v1 - v0
    l2 = np.sum(e * e, axis=-1)
    q = local[:, None, :]
    u = np.clip(np.sum((q - v0) * e, axis=-1) / l2, 0.0, 1.0)
    near = v0 + u[..., None] * e
    d = np.min(np.hypot(q[..., 0] - near[..., 0], q[..., 1] - near[..., 1]), axis=1)
    return np.where(inside(fp, local), 0.0, d)


def distance_to_world(
    fp: Footprint, x: float, y: float, theta: float, segments: np.ndarray, circles: np.ndarray
) -> float:
    """Smallest distance (m) from the placed footprint to world segments (N, 4) and circles
    (M, 3: cx, cy, r); 0 on contact or overlap, inf in an empty world."""
    d = distance_to_segments(fp, x, y, theta, segments)
    circ = np.asarray(circles, dtype=float).reshape(-1, 3)
    if len(circ):
        dc = distance_to_points(fp, x, y, theta, circ[:, 0:2]) - circ[:, 2]
        d = min(d, max(float(np.min(dc)), 0.0))
    return d


def distances_to_world(
    fp: Footprint, poses: np.ndarray, segments: np.ndarray, circles: np.ndarray,
    chunk: int = 256,
) -> np.ndarray:
    """:func:`distance_to_world` (m) at each of (P, 3) poses (x m, y m, theta rad), batched.

    The same element-wise operations as the one-pose functions, over a pose axis (``chunk``
    poses at a time bounds the temporaries), so each value equals :func:`distance_to_world`'s
    exactly; a log's thousands of poses cost a few dozen numpy calls instead of a few per pose.
    """
    ps = np.asarray(poses, dtype=float).reshape(-1, 3)
    segs = np.asarray(segments, dtype=float).reshape(-1, 4)
    circ = np.asarray(circles, dtype=float).reshape(-1, 3)
    out = np.full(len(ps), math.inf)
    for k in range(0, len(ps), chunk):
        out[k:k + chunk] = _distances_chunk(fp, ps[k:k + chunk], segs, circ)
    return out


def _distances_chunk(fp: Footprint, ps: np.ndarray, segs: np.ndarray,
                     circ: np.ndarray) -> np.ndarray:
    x, y, th = ps[:, 0], ps[:, 1], ps[:, 2]
    c, s = np.cos(th), np.sin(th)
    d = np.full(len(ps), math.inf)
    if len(segs):
        v = fp.vertices
        # placed(): corners (P, K, 2) in the world frame
        cx = x[:, None] + c[:, None] * v[:, 0] - s[:, None] * v[:, 1]
        cy = y[:, None] + s[:, None] * v[:, 0] + c[:, None] * v[:, 1]
        corners = np.stack([cx, cy], axis=2)
        a0 = corners[:, :, None, :]
        a1 = np.roll(corners, -1, axis=1)[:, :, None, :]
        b0 = segs[None, None, :, 0:2]
        b1 = segs[None, None, :, 2:4]
        d = np.min(_seg_seg_dist(a0, a1, b0, b1), axis=(1, 2))
        # a segment entirely inside the body touches no edge (_to_local per pose)
        dx = segs[None, :, 0] - x[:, None]
        dy = segs[None, :, 1] - y[:, None]
        local = np.stack([c[:, None] * dx + s[:, None] * dy, -s[:, None] * dx + c[:, None] * dy],
                         axis=2)
        d = np.where((d > 0.0) & np.any(inside(fp, local), axis=1), 0.0, d)
    if len(circ):
        dx = circ[None, :, 0] - x[:, None]
        dy = circ[None, :, 1] - y[:, None]
        local = np.stack([c[:, None] * dx + s[:, None] * dy, -s[:, None] * dx + c[:, None] * dy],
                         axis=2)  # (P, M, 2)
        v0 = fp.vertices[None, None, :, :]
        v1 = np.roll(fp.vertices, -1, axis=0)[None, None, :, :]
        e = v1 - v0
        l2 = np.sum(e * e, axis=-1)
        q = local[:, :, None, :]
        u = np.clip(np.sum((q - v0) * e, axis=-1) / l2, 0.0, 1.0)
        near = v0 + u[..., None] * e
        dp = np.min(np.hypot(q[..., 0] - near[..., 0], q[..., 1] - near[..., 1]), axis=2)
        dp = np.where(inside(fp, local), 0.0, dp)
        dc = dp - circ[None, :, 2]
        d = np.minimum(d, np.maximum(np.min(dc, axis=1), 0.0))
    return d


def swing_bound(fp: Footprint, ds: float, dtheta: float) -> float:
    """Upper bound (m) on how far any body point moves for a translation ``ds`` (m) of the
    axle centre plus a rotation ``dtheta`` (rad): abs(ds) + r_max abs(dtheta)."""
    return abs(ds) + fp.r_max * abs(dtheta)
