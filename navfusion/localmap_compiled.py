"""Compiled kernel for :meth:`navfusion.localmap.LocalMap.add_readings` (optional: the
``fast`` extra, numba).

The numpy update evaluates every cone on the union of the cycle's bounding boxes in a few
dozen array calls on float32 temporaries (~0.3 ms per cycle, docs/benchmarks.md); this kernel
walks the same cells of the same boxes once, selected by the one switch
:func:`navfusion.kernels.use_compiled`. :func:`add_readings` also works out the cones'
geometry (sensor poses, the five edge points, the bounding boxes) that the numpy path does
in a Python loop, in the same float64 operations in the same order: numba's ``math.cos`` and
``math.sin`` call the C library's, as CPython's do, so the boxes and the float32 parameters
are the same numbers (``tests/navfusion/test_nf_localmap_compiled.py`` compares
:func:`trig` with CPython's ``math`` on many angles).

**Same grid, bit for bit.** Each cell's update is the numpy path's float32 arithmetic in its
order, with each Python constant rounded to float32 where numpy rounds it (numpy 2 casts a
Python float to the array's float32 in arithmetic and in comparisons); the updates of a cell
are summed in float64 in the readings' order, as ``np.bincount`` does, added to the float32
log-odds in float64, clipped, and stored as float32; only the cells some cone updated are
written back (numpy's clip of any other cell's value plus 0.0 gives the value back: the grid
only ever holds values within the clamp, and no -0.0). numba compiles without ``fastmath`` (no
reassociation, no fused multiply-add). ``tests/navfusion/test_nf_localmap_compiled.py``
replays runs' readings through both and compares the grids.

Import :data:`AVAILABLE` to know whether numba is installed.
"""

from __future__ import annotations

import math

import numpy as np

from navfusion.jit import AVAILABLE, njit  # noqa: F401 (AVAILABLE: for callers)


@njit(cache=True)
def add_cones(logodds: np.ndarray, boxes: np.ndarray, params: np.ndarray, x0: float,
              y0: float, cell: float, union: np.ndarray, k32: np.ndarray,
              l_clamp: float) -> bool:
    """Fold the cones into ``logodds`` (float32, rows y, columns x) in place.

    Args:
        boxes: (cones, 4) int64 (i0, i1, j0, j1), each cone's bounding box (cells).
        params: (cones, 7) float32 (sensor x m, y m, cos and sin of its heading, range m,
            reach m, 1 for an echo else 0), as the numpy path's array.
        x0, y0, cell: the window's origin and cell (m).
        union: (bi0, bi1, bj0, bj1), the union of the boxes.
        k32: float32 constants (min along m, 1 / tan(half angle), band m, l_free, l_occ,
            1 - edge_weight, arc_ref m, 2 x half angle rad).
        l_clamp: the log-odds clamp.

    Returns:
        True if any cell got a non-zero update (the grid changed).
    """
    bi0, bi1, bj0, bj1 = union[0], union[1], union[2], union[3]
    bw = bj1 - bj0
    total = np.zeros((bi1 - bi0, bw))
    xc = np.empty(bw, dtype=np.float32)
    for j in range(bw):
        xc[j] = np.float32(x0 + (bj0 + j + 0.5) * cell)
    yc = np.empty(bi1 - bi0, dtype=np.float32)
    for i in range(bi1 - bi0):
        yc[i] = np.float32(y0 + (bi0 + i + 0.5) * cell)
    min_along, inv_tan, band = k32[0], k32[1], k32[2]
    l_free, l_occ, slope, arc_ref, two_half = k32[3], k32[4], k32[5], k32[6], k32[7]
    zero = np.float32(0.0)
    one = np.float32(1.0)
    changed = False
    # per row of the union, the columns that got an update (the write-back visits only those)
    touch_lo = np.full(bi1 - bi0, bw, dtype=np.int64)
    touch_hi = np.zeros(bi1 - bi0, dtype=np.int64)
    for q in range(boxes.shape[0]):
        sx, sy, cs, sn = params[q, 0], params[q, 1], params[q, 2], params[q, 3]
        r, reach, echo = params[q, 4], params[q, 5], params[q, 6]
        free_to = reach - band
        share = arc_ref / (two_half * r)
        if one < share:
            share = one
        gain = l_occ * share
        # the cone's two edges as half-planes n . (cell - sensor) >= 0 (float64), to skip
        # the cells of a row that lie a cell or more outside both: only where an edge is
        # steep enough (abs(nx) > 0.05) that rounding cannot move its crossing by a cell
        t = 1.0 / np.float64(inv_tan) if inv_tan > zero else 0.0
        c64, s64 = np.float64(cs), np.float64(sn)
        nx1, ny1 = t * c64 + s64, t * s64 - c64
        nx2, ny2 = t * c64 - s64, t * s64 + c64
        narrow = t > 0.0
        for i in range(boxes[q, 0], boxes[q, 1]):
            dy = yc[i - bi0] - sy
            ja, jb = boxes[q, 2], boxes[q, 3]
            if narrow:
                dy64 = np.float64(yc[i - bi0]) - np.float64(sy)
                lo_x, hi_x = -np.inf, np.inf
                for nx, ny in ((nx1, ny1), (nx2, ny2)):
                    if nx > 0.05:
                        lo_x = max(lo_x, -ny * dy64 / nx)
                    elif nx < -0.05:
                        hi_x = min(hi_x, -ny * dy64 / nx)
                if lo_x > -np.inf:
                    ja = max(ja, int(np.floor((np.float64(sx) + lo_x - x0) / cell - 0.5)) - 1)
                if hi_x < np.inf:
                    jb = min(jb, int(np.floor((np.float64(sx) + hi_x - x0) / cell - 0.5)) + 2)
            for j in range(ja, jb):
                dx = xc[j - bj0] - sx
                along = dx * cs + dy * sn
                if not along > zero:
                    continue
                across = np.abs(dy * cs - dx * sn)
                spread = across / (along if along > min_along else min_along) * inv_tan
                if not spread <= one:
                    continue
                d = np.sqrt(dx * dx + dy * dy)
                upd = zero
                if d < free_to:
                    upd = l_free
                if echo > zero and np.abs(d - r) <= band:
                    upd = gain * (one - slope * spread)
                if upd != zero:
                    total[i - bi0, j - bj0] += np.float64(upd)
                    changed = True
                    touch_lo[i - bi0] = min(touch_lo[i - bi0], j - bj0)
                    touch_hi[i - bi0] = max(touch_hi[i - bi0], j - bj0 + 1)
    if not changed:
        return False
    # a cell without an update keeps its value: numpy's clip of its value plus 0.0 gives it
    # back, as every value the grid holds is within the clamp (only clipped sums, shifted
    # values and zeros are stored) and none is -0.0 (a sum with +0.0 is never -0.0)
    for i in range(bi1 - bi0):
        for j in range(touch_lo[i], touch_hi[i]):
            v = np.float64(logodds[bi0 + i, bj0 + j]) + total[i, j]
            if v < -l_clamp:
                v = -l_clamp
            elif v > l_clamp:
                v = l_clamp
            logodds[bi0 + i, bj0 + j] = np.float32(v)
    return True


@njit(cache=True)
def trig(a: float) -> tuple[float, float]:
    """(cos a, sin a) (a in rad) as :func:`add_readings` computes them."""
    return math.cos(a), math.sin(a)


@njit(cache=True)
def add_readings(logodds: np.ndarray, readings: np.ndarray, x0: float, y0: float,
                 geo: np.ndarray, k32: np.ndarray, l_clamp: float) -> bool:
    """:meth:`navfusion.localmap.LocalMap.add_readings` on ``logodds`` (float32, square) in
    place: each reading's cone box and parameters as the numpy path's loop computes them,
    then :func:`add_cones`.

    Args:
        readings: (n, 7) float64 rows (robot x m, y m, theta rad, mount x m, y m, heading
            rad, range m).
        x0, y0: the window's origin (m).
        geo: float64 (cell m, min range m, the no-echo range m (max range - tolerance),
            use range m, band m, cone half angle rad).
        k32, l_clamp: as for :func:`add_cones`.

    Returns:
        True if any cell got a non-zero update (the grid changed).
    """
    cell, min_range, no_echo, use_range, band, half = (geo[0], geo[1], geo[2], geo[3],
                                                       geo[4], geo[5])
    n = logodds.shape[0]
    m = readings.shape[0]
    boxes = np.empty((m, 4), dtype=np.int64)
    params = np.empty((m, 7), dtype=np.float32)
    q = 0
    for k in range(m):
        x, y, th = readings[k, 0], readings[k, 1], readings[k, 2]
        mx, my, mh, r = readings[k, 3], readings[k, 4], readings[k, 5], readings[k, 6]
        if not r > min_range:
            continue  # blanked by the ringdown: says nothing about the cone
        ct, st = trig(th)
        sx = x + ct * mx - st * my
        sy = y + st * mx + ct * my
        sh = th + mh
        echo = r < no_echo and r <= use_range
        reach = use_range if use_range < r else r
        outer = reach + band if echo else reach
        lx = hx = sx
        ly = hy = sy
        for e in (-1.0, -0.5, 0.0, 0.5, 1.0):
            ce, se = trig(sh + e * half)
            px = sx + outer * ce
            py = sy + outer * se
            lx = min(lx, px)
            hx = max(hx, px)
            ly = min(ly, py)
            hy = max(hy, py)
        j0 = max(int(math.floor((lx - x0) / cell)), 0)
        j1 = min(int(math.floor((hx - x0) / cell)) + 1, n)
        i0 = max(int(math.floor((ly - y0) / cell)), 0)
        i1 = min(int(math.floor((hy - y0) / cell)) + 1, n)
        if i0 >= i1 or j0 >= j1:
            continue
        boxes[q, 0], boxes[q, 1], boxes[q, 2], boxes[q, 3] = i0, i1, j0, j1
        ch, sn = trig(sh)
        params[q, 0], params[q, 1], params[q, 2], params[q, 3] = sx, sy, ch, sn
        params[q, 4], params[q, 5], params[q, 6] = r, reach, 1.0 if echo else 0.0
        q += 1
    if q == 0:
        return False
    b = boxes[:q]
    union = np.array([b[:, 0].min(), b[:, 1].max(), b[:, 2].min(), b[:, 3].max()])
    return add_cones(logodds, b, params[:q], x0, y0, cell, union, k32, l_clamp)
