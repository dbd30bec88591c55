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

**Only the packed entries that can be non-zero.** ``World._pack`` fills each obstacle's rows
of ``ks`` / ``kc`` in fixed columns (a segment's denominator in columns 0 and 1, its ``t``
numerator in 2, 3 and 7, its ``u`` numerator in 0, 1 and 4; a circle's ``b`` in 0, 1 and 5,
its ``c`` in 2, 3, 6 and 7) and leaves the others exactly 0. :func:`_cast` sums only those
terms, in the same index order: a product with an exact zero is a signed zero (the rays are
finite), and adding one leaves a non-zero partial sum unchanged, so every sum is the 8-term
sum bit for bit (at most the sign of a zero result differs, which no comparison or division
here can see: a zero denominator is skipped, and ``-0.0`` and ``0.0`` compare equal). The
edge echoes test a point's range before its bearing (the same conjunction, the ``atan2``
only for the points in range). ``tests/firmware_mock/test_sonar_compiled_exact.py`` holds
both to the full 8-term kernel, bit for bit.
"""

from __future__ import annotations

import math

import numpy as np

from p2dx.jit import AVAILABLE, njit  # noqa: F401 (AVAILABLE: for callers)


@njit(cache=True)
def _cast(row: np.ndarray, ks: np.ndarray, kc: np.ndarray) -> float:
    """Distance (m) along the ray ``row`` (the 8 quantities of World.cast_rows) to the first
    packed obstacle of ``ks`` (3N, 8) and ``kc`` (2M, 8) as ``World._pack`` lays them out;
    inf if none.

    Only the entries ``_pack`` can set are read (see the module docstring: the other terms
    of the 8-term sums are exact zeros, and dropping them leaves every sum as it was)."""
    r0, r1, r2, r3, r4, r5, r6, r7 = (row[0], row[1], row[2], row[3], row[4], row[5], row[6],
                                      row[7])
    best = np.inf
    ns = ks.shape[0] // 3
    for k in range(ns):
        # den: columns 0, 1; t numerator: 2, 3, 7; u numerator: 0, 1, 4 (World._pack)
        den = ks[k, 0] * r0 + ks[k, 1] * r1
        if not abs(den) > 1e-12:
            continue
        j = ns + k
        tn = ks[j, 2] * r2 + ks[j, 3] * r3 + ks[j, 7] * r7
        j += ns
        un = ks[j, 0] * r0 + ks[j, 1] * r1 + ks[j, 4] * r4
        t = tn / den
        u = un / den
        m = min(t, u, 1.0 - u)
        if m >= 0.0 and t < best:
            best = t
    nc = kc.shape[0] // 2
    for k in range(nc):
        # b: columns 0, 1, 5; c: 2, 3, 6, 7 (World._pack)
        b = kc[k, 0] * r0 + kc[k, 1] * r1 + kc[k, 5] * r5
        j = nc + k
        c = kc[j, 2] * r2 + kc[j, 3] * r3 + kc[j, 6] * r6 + kc[j, 7] * r7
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
            if not (r < best and r > 0.0):
                continue  # the range test first: most points are behind the echo
            ang = math.atan2(dy, dx)
            bearing = ang - head
            bearing = (bearing + math.pi) % (2.0 * math.pi) - math.pi
            if abs(bearing) <= half_beam:
                rs[nc] = r
                angs[nc] = ang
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
