"""Compiled ray casting for :meth:`firmware_mock.sonar.SonarRing.ranges` (optional: numba,
the project's ``fast`` extra).

The numpy ring casts a SIP cycle's firings in one batch, but the batch is small (4-16
firings x 5 rays against a few dozen obstacles), so its cost is the ~50 numpy calls around
the arithmetic (the pose transforms, the cast, the edge echoes and their visibility rays).
:func:`cast_firings` does the same steps as loops in one call. ``SonarRing.compiled`` picks
it (the simulator sets it from ``navfusion.kernels.use_compiled``; the mock itself never
reads the switch: firmware_mock imports nothing from navfusion).

**Same ranges to ~1e-12 m, not bit for bit.** The numpy path forms the world-frame rays and
the obstacle quantities by matrix products (BLAS: its order of the 8-term sums, and whether
it fuses multiply-adds, is the library's); here the same 8-term sums run in index order.
The two therefore differ in the last bits of a range (a few 1e-16 m relative), and a tie
(an edge point at exactly the hit distance, two candidates at exactly the same range) can
resolve either way between two values that agree to that precision. The SIP carries each
range in whole millimetres, so a reading the client sees differs only where a range lies
within ~1e-12 m of a rounding boundary. ``tests/firmware_mock/test_sonar_compiled.py`` checks
the ranges at thousands of poses in shipped and generated worlds and the millimetres sent.
"""

from __future__ import annotations

import math

import numpy as np

from p2dx.jit import AVAILABLE, njit  # noqa: F401 (AVAILABLE: for callers)


@njit(cache=True)
def _cast(row: np.ndarray, ks: np.ndarray, kc: np.ndarray) -> float:
    """Distance (m) along the ray ``row`` (the 8 quantities of World.cast_rows) to the first
    packed obstacle of ``ks`` (3N, 8) and ``kc`` (2M, 8); inf if none."""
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


@njit(cache=True)
def _row(ox: float, oy: float, ux: float, uy: float, out: np.ndarray) -> None:
    out[0], out[1], out[2], out[3] = ux, uy, ox, oy
    out[4] = ox * uy - oy * ux
    out[5] = ox * ux + oy * uy
    out[6] = ox * ox + oy * oy
    out[7] = 1.0


@njit(cache=True)
def cast_firings(poses: np.ndarray, sonar: np.ndarray, px: np.ndarray, py: np.ndarray,
                 ph: np.ndarray, offsets: np.ndarray, ks: np.ndarray, kc: np.ndarray,
                 pts: np.ndarray, max_range: float, half_beam: float,
                 edge_candidates: int) -> np.ndarray:
    """The nearest echo (m; inf if none within ``max_range``) of each firing, before noise.

    Args:
        poses: (F, 3) robot pose (x m, y m, theta rad) of each firing.
        sonar: (F,) transducer number of each firing.
        px, py, ph: transducer mounting poses (m, m, rad; robot frame).
        offsets: ray directions across the cone (rad, from the axis).
        ks, kc: packed obstacles (World.cast_rows).
        pts: (K, 3) edge points x, y (m), radius (m) (World.edge_points or near_edges).
        half_beam: half the cone's width (rad).
        edge_candidates: edge points checked per firing, nearest first.
    """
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
            _row(ox, oy, c * u - s * v, s * u + c * v, row)
            t = _cast(row, ks, kc)
            if t < best:
                best = t
        if best > max_range:
            best = np.inf
        # edge echoes: the nearest few end points and circles inside the cone, if in sight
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
            # the q-th nearest candidate, swapped to position q (a partial selection sort:
            # the same candidates as a full sort, unless two lie at exactly the same range)
            e = q
            for z in range(q + 1, nc):
                if rs[z] < rs[e]:
                    e = z
            rs[q], rs[e] = rs[e], rs[q]
            angs[q], angs[e] = angs[e], angs[q]
            r = rs[q]
            _row(ox, oy, math.cos(angs[q]), math.sin(angs[q]), row)
            hit = _cast(row, ks, kc)
            if hit > max_range:
                hit = np.inf
            if hit >= r - 1e-3 and r < best:
                best = r
        out[f] = best
    return out
