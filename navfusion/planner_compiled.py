"""Compiled twins of the planner's carrot, sight line, cost grid and passage interval (optional:
the ``fast`` extra, numba).

:func:`navfusion.controllers.planner.carrot` walks the field downhill cell by cell in Python
and tests every trace point's sight line in one numpy batch (~0.2 ms a cycle, about half the
planner's own time, docs/benchmarks.md); :func:`carrot` here runs the same walk and the same
sight lines as loops, and :func:`line_cost` the straight segment's test. The planner picks
them when its grid's sweeps are compiled (``Lines.compiled``, the one switch
:func:`navfusion.kernels.use_compiled`). The logic stays in the planner's module: these
functions repeat it step by step and must change with it
(``tests/navfusion/test_nf_planner_compiled.py`` compares both on random fields and on the
fields of real runs).

**Same carrot, bit for bit.** The walk reads the same float64 field in the same neighbour
order (the planner's ``_NEIGH``, its weights passed in); the samples of a sight line are
``np.linspace``'s (``k * (1 / (n - 1))``, the last exactly 1) and their cells the numpy
path's ``floor((y0 + t (y1 - y0) - plan.y0) / cell)``; the costs' running maximum and the
``+ 1e-9`` margin are taken in the costs' dtype (float32 for the planner's, as numpy 2 adds a
Python float to a float32 array). The number of samples of each line is the planner's
``_sample_count``, ``max(2, int(hypot / (cell / 2)) + 1)`` with CPython's ``math.hypot``;
the C library's, which numba calls, differs from it in the last bit in ~0.6 % of calls, so
:func:`carrot_pick` counts with numba's only where the quotient is more than 1e-12
(relative) from a whole number, far beyond any last bit, and hands the rest to Python
(:func:`_counted`); :func:`line_cost` counts in Python. numba compiles without
``fastmath`` (no reassociation, no fused multiply-add). Units: m.

:func:`plan_cost` is the planner's cost grid (its ``_cost_numpy``) in one pass, and
:func:`lane` the passage's interval (:func:`navfusion.controllers.passage.lane`), each
compared with its numpy twin in the same test file.

Import :data:`AVAILABLE` to know whether numba is installed.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from navfusion.controllers.passage import Lane
from navfusion.jit import AVAILABLE, njit  # noqa: F401 (AVAILABLE: for callers)


@njit(cache=True)
def _value(d: np.ndarray, i: int, j: int) -> float:
    if 0 <= i < d.shape[0] and 0 <= j < d.shape[1]:
        return d[i, j]
    return np.inf


@njit(cache=True)
def trace(d: np.ndarray, i: int, j: int, steps: int, lookahead: float, cell: float,
          ndi: np.ndarray, ndj: np.ndarray, nw: np.ndarray, out: np.ndarray) -> int:
    """The carrot's downhill trace on the field ``d`` (m) from cell (i, j): its cells in
    ``out`` (rows (i, j)); returns their count, 0 if the neighbourhood is unreached.
    ``steps``: the walk's bound (``ceil(lookahead / cell) + 1``); ``ndi``, ``ndj``, ``nw``:
    the neighbours in the planner's order and their weights (cells)."""
    best = _value(d, i, j)
    if not np.isfinite(best):
        for k in range(ndi.size):  # (i, j) moves with each better neighbour, as the planner's
            v = _value(d, i + ndi[k], j + ndj[k])
            if v < best:
                best, i, j = v, i + ndi[k], j + ndj[k]
        if not np.isfinite(best):
            return 0
    out[0, 0], out[0, 1] = i, j
    n = 1
    travelled = 0.0
    for _ in range(steps):
        cur = _value(d, i, j)
        if cur <= 0.0 or travelled >= lookahead:
            break
        nk = -1
        for k in range(ndi.size):
            v = _value(d, i + ndi[k], j + ndj[k])
            if v < cur:
                cur, nk = v, k
        if nk < 0:
            break
        i, j = i + ndi[nk], j + ndj[nk]
        travelled += nw[nk] * cell
        out[n, 0], out[n, 1] = i, j
        n += 1
    return n


@njit(cache=True)
def line_max(cost: np.ndarray, n: int, x0: float, y0: float, x1: float, y1: float,
             px0: float, py0: float, cell: float) -> float:
    """The largest cost on ``n`` samples of the segment (x0, y0)-(x1, y1) (m) of the grid
    with origin (px0, py0) and ``cell`` (m), as a float64 (exact: a float32 widens without
    rounding); inf if a sample leaves the grid."""
    step = 1.0 / (n - 1)
    dy, dx = y1 - y0, x1 - x0
    worst = -np.inf
    for k in range(n):
        t = 1.0 if k == n - 1 else k * step
        ii = int(np.floor((y0 + t * dy - py0) / cell))
        jj = int(np.floor((x0 + t * dx - px0) / cell))
        if ii < 0 or jj < 0 or ii >= cost.shape[0] or jj >= cost.shape[1]:
            return np.inf
        c = float(cost[ii, jj])
        if c > worst:
            worst = c
    return worst


@njit(cache=True)
def farthest_seen(cost: np.ndarray, cells: np.ndarray, counts: np.ndarray, x: float,
                  y: float, px0: float, py0: float, cell: float, eps: Any) -> int:
    """The index (1..) of the farthest trace cell in straight sight from (x, y) (m): whose
    segment's largest cost is at most the running maximum of the trace's costs up to it plus
    ``eps`` (the costs' dtype); 1 (the first step) if none. ``counts[k]``: samples of the
    segment to cell k (k >= 1)."""
    n = counts.size
    worst = cost[cells[0, 0], cells[0, 1]]
    best = 1
    for k in range(1, n):
        c = cost[cells[k, 0], cells[k, 1]]
        if c > worst:
            worst = c
        ex = px0 + (cells[k, 1] + 0.5) * cell
        ey = py0 + (cells[k, 0] + 0.5) * cell
        # the margin added in the costs' dtype, then compared exactly (both widen to float64)
        if line_max(cost, counts[k], x, y, ex, ey, px0, py0, cell) <= float(worst + eps):
            best = k
    return best


@njit(cache=True)
def plan_cost(logodds: np.ndarray, lo: Any, hi: Any, span: Any, occ_cost: Any,
              wall_cost: Any, disc: np.ndarray, soft_add: Any, soft_k: int) -> np.ndarray:
    """The planner's coarse cost multiplier grid (float32, cells of 2 x 2 map cells) from the
    map's float32 ``logodds``, in one pass instead of the numpy path's dozen (its
    ``_start_plan``): the disc maximum over ``disc`` (rows (row offset, half-width) of
    :func:`navfusion.pathfield._disc_rows`), its 2 x 2 block minimum ev, then
    ``1 + occ_cost clip((ev - lo) / span, 0, 1)``, ``+ wall_cost`` where ev >= hi, and
    ``+ soft_add`` once per ring r = 1 .. ``soft_k`` holding a coarse cell with an obstacle
    within r cells (0: no rings). Every constant is a float32, as numpy rounds the Python
    floats; needs lo < hi.

    The disc maximum is stamped from the cells above ``lo`` onto a grid of ``lo`` (the
    disc is symmetric, so stamping gives the same maxima): the cost reads ev only through
    max(ev, lo) (below lo the clip gives 0 and ev < hi), and maxima and minima are exact in
    any order, so every cell's cost is the numpy path's float32 sum, term by term; a cell
    whose ev is lo (no evidence, most of them) takes the clip's value at 0 made once, and its
    soft rings are counted from a table of the squared distance (the same adds, in number)."""
    n0, n1 = logodds.shape
    m0, m1 = n0 // 2, n1 // 2
    top = np.full((n0, n1), lo, dtype=np.float32)  # max(disc maximum, lo)
    occ = np.zeros((m0, m1), dtype=np.bool_)  # a coarse cell holding a cell above lo
    for i in range(n0):
        for j in range(n1):
            v = logodds[i, j]
            if not v > lo:
                continue
            if i < 2 * m0 and j < 2 * m1:
                occ[i // 2, j // 2] = True
            for q in range(disc.shape[0]):
                a = i + disc[q, 0]
                if a < 0 or a >= n0:
                    continue
                w = disc[q, 1]
                row = top[a]
                for b in range(max(j - w, 0), min(j + w + 1, n1)):
                    if v > row[b]:
                        row[b] = v
    far = soft_k * soft_k + 1
    near = np.full((m0, m1), far, dtype=np.int64)  # squared cells to the nearest obstacle
    if soft_k > 0:
        for i in range(m0):
            for j in range(m1):
                if not occ[i, j]:
                    continue
                for a in range(max(i - soft_k, 0), min(i + soft_k + 1, m0)):
                    da = (a - i) * (a - i)
                    for b in range(max(j - soft_k, 0), min(j + soft_k + 1, m1)):
                        q = da + (b - j) * (b - j)
                        if q < near[a, b]:
                            near[a, b] = q
    # rings[q]: how many rings r = 1 .. soft_k hold a cell q squared cells from an obstacle
    # (in the disc of radius r round its coarse cell: q <= r^2)
    rings = np.zeros(far + 1, dtype=np.int64)
    for q in range(far + 1):
        for r in range(1, soft_k + 1):
            if q <= r * r:
                rings[q] += 1
    zero = np.float32(0.0)
    one = np.float32(1.0)
    # ev at lo (no evidence: most cells): the clip's t is (lo - lo) / span = 0 and ev < hi
    free = one + occ_cost * zero
    cost = np.empty((m0, m1), dtype=np.float32)
    for i in range(m0):
        for j in range(m1):
            e = top[2 * i, 2 * j]
            for v in (top[2 * i, 2 * j + 1], top[2 * i + 1, 2 * j], top[2 * i + 1, 2 * j + 1]):
                if v < e:
                    e = v
            if e == lo:
                c = free
            else:
                t = (e - lo) / span
                if t < zero:
                    t = zero
                if t > one:
                    t = one
                c = one + occ_cost * t
                if e >= hi:
                    c += wall_cost
            for _ in range(rings[near[i, j]]):  # one float32 add per ring, as in numpy
                c += soft_add
            cost[i, j] = c
    return cost


@njit(cache=True)
def lane_bounds(xy: np.ndarray, slack: np.ndarray, x: float, y: float, ux: float, uy: float,
                reach: float, width: float) -> tuple[bool, float, float, float]:
    """:func:`navfusion.controllers.passage.lane`'s interval from the robot (x, y) along the
    unit vector (ux, uy) (m): (found, left, right, along), the same float64 arithmetic per
    point and the same first-best points as numpy's argmin / argmax."""
    il = -1
    ir = -1
    best_lo = 0.0
    best_hi = 0.0
    al = 0.0
    ar = 0.0
    for k in range(xy.shape[0]):
        px = xy[k, 0] - x
        py = xy[k, 1] - y
        along = px * ux + py * uy
        across = py * ux - px * uy  # left of the line positive
        if not (along >= 0.0 and along <= reach and abs(across) <= width):
            continue
        if across > 0.0:
            lo = across - slack[k]
            if il < 0 or lo < best_lo:
                il, best_lo, al = k, lo, along
        else:
            hi = across + slack[k]
            if ir < 0 or hi > best_hi:
                ir, best_hi, ar = k, hi, along
    if il < 0 or ir < 0:
        return False, 0.0, 0.0, 0.0
    return True, best_lo, best_hi, 0.5 * (al + ar)


def lane(xy: np.ndarray, slack: np.ndarray, x: float, y: float, aim: tuple[float, float],
         reach_m: float, width_m: float) -> Any:
    """:func:`navfusion.controllers.passage.lane` (the free interval across the line toward
    ``aim``, m; None when one side is empty), the same interval, compiled."""
    dx, dy = aim[0] - x, aim[1] - y
    dist = math.hypot(dx, dy)
    if dist < 1e-6 or len(xy) == 0:
        return None
    found, left, right, along = lane_bounds(xy, slack, x, y, dx / dist, dy / dist, reach_m,
                                            width_m)
    return Lane(left, right, along) if found else None


def _neighbours() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    from navfusion.controllers.planner import _NEIGH

    ndi = np.array([n[0] for n in _NEIGH], dtype=np.int64)
    ndj = np.array([n[1] for n in _NEIGH], dtype=np.int64)
    return ndi, ndj, np.array([n[2] for n in _NEIGH], dtype=np.float64)


_NB: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
_EPS: dict[Any, Any] = {}


@njit(cache=True)
def carrot_pick(d: np.ndarray, cost: np.ndarray, i: int, j: int, steps: int, lookahead: float,
                cell: float, ndi: np.ndarray, ndj: np.ndarray, nw: np.ndarray, x: float,
                y: float, px0: float, py0: float, eps: Any, cells: np.ndarray,
                counts: np.ndarray) -> tuple[int, int]:
    """:func:`trace` and :func:`farthest_seen` in one call: (trace length, index of the
    carrot's cell in ``cells``). Each sight line's sample count is the planner's
    ``max(2, int(hypot / (cell / 2)) + 1)`` with numba's hypot, which may differ from
    CPython's in the last bit: where the quotient lies within 1e-12 (relative) of an
    integer, so that a last bit could move it across, its count is left at -1 and the index
    returned is -1, for the caller to count those in Python (:func:`_counted`)."""
    n = trace(d, i, j, steps, lookahead, cell, ndi, ndj, nw, cells)
    if n <= 1:
        return n, 0
    h = 0.5 * cell
    sure = True
    counts[0] = 0
    for q in range(1, n):
        ex = px0 + (cells[q, 1] + 0.5) * cell
        ey = py0 + (cells[q, 0] + 0.5) * cell
        f = math.hypot(ex - x, ey - y) / h
        lo, hi = int(f * (1.0 - 1e-12)), int(f * (1.0 + 1e-12))
        if lo == hi:
            counts[q] = max(2, lo + 1)
        else:
            counts[q] = -1
            sure = False
    if not sure:
        return n, -1
    return n, farthest_seen(cost, cells[:n], counts[:n], x, y, px0, py0, cell, eps)


def _counted(plan: Any, x: float, y: float, cells: np.ndarray, counts: np.ndarray,
             n: int) -> None:
    """The sample counts :func:`carrot_pick` left at -1, by CPython's hypot (the planner's
    ``_sample_count`` expression)."""
    cell = plan.cell
    h = 0.5 * cell
    for q in range(1, n):
        if counts[q] < 0:
            ex = plan.x0 + (int(cells[q, 1]) + 0.5) * cell
            ey = plan.y0 + (int(cells[q, 0]) + 0.5) * cell
            counts[q] = max(2, int(math.hypot(ex - x, ey - y) / h) + 1)


def carrot(plan: Any, x: float, y: float, lookahead: float) -> tuple[float, float] | None:
    """:func:`navfusion.controllers.planner.carrot` (m), the same point, compiled."""
    global _NB
    if _NB is None:
        _NB = _neighbours()
    cell = plan.cell
    i, j = plan.cell_of(x, y)
    steps = int(math.ceil(lookahead / cell)) + 1
    cost = plan.cost
    # the trace's and the counts' arrays, kept with the plan while the walk's bound is the
    # same (the kernels write every entry they read back)
    kept = getattr(plan, "_carrot_scratch", None)
    if kept is None or kept[0] != steps:
        kept = plan._carrot_scratch = (steps, np.empty((steps + 1, 2), dtype=np.int64),
                                       np.empty(steps + 1, dtype=np.int64))
    _, cells, counts = kept
    eps = _EPS.get(cost.dtype)
    if eps is None:  # the margin in the costs' dtype, as numpy adds it
        eps = _EPS[cost.dtype] = cost.dtype.type(1e-9)
    n, k = carrot_pick(plan.d, cost, i, j, steps, lookahead, cell, *_NB, x, y, plan.x0,
                       plan.y0, eps, cells, counts)
    if n == 0:
        return None
    if k < 0:  # a count too close to call with numba's hypot
        _counted(plan, x, y, cells, counts, n)
        k = farthest_seen(cost, cells[:n], counts[:n], x, y, plan.x0, plan.y0, cell, eps)
    # Plan.centre's expression
    return plan.x0 + (int(cells[k, 1]) + 0.5) * cell, plan.y0 + (int(cells[k, 0]) + 0.5) * cell


def line_cost(plan: Any, x0: float, y0: float, x1: float, y1: float) -> float:
    """:func:`navfusion.controllers.planner.line_cost` (the segment's largest cost multiplier;
    inf if it leaves the grid), the same value, compiled."""
    n = max(2, int(math.hypot(x1 - x0, y1 - y0) / (0.5 * plan.cell)) + 1)  # _sample_count's
    return line_max(plan.cost, n, x0, y0, x1, y1, plan.x0, plan.y0, plan.cell)
