"""Compiled A* for :func:`navfusion.worldgen.grid.astar` (optional: the ``fast`` extra, numba),
selected by the one switch :func:`navfusion.kernels.use_compiled`.

The Python search pops ~10 000 cells per world from a heap of tuples and looks their
neighbours up in dicts (~45 ms a search, ~80 % of generating a world); this kernel runs the
same search on arrays.

**The same cells, ties included.** A world file must be the same byte for byte with or
without numba, so the search must make the Python one's every choice. It does the same
steps: the heap holds (f, g, row, column) tuples, ordered as Python orders (f, g, (row,
column)); numba's ``heapq`` is CPython's pure-Python heap algorithm, which the C one
reproduces, so pushes and pops leave the same heap; the neighbours come in the Python's
``_STEPS`` order with its weights passed in; a cell's cost so far is improved only when
strictly smaller; a popped cell already done is skipped. The heuristic is a table of
CPython's own ``math.hypot`` of the offsets, filled by the caller (the C library's, which
numba would call, can differ from it in the last bit), and per-cell step costs are taken in
float64 in the Python's order (``w * 0.5 * (a + b)``); other cost dtypes take the Python
path. numba compiles without ``fastmath``. ``tests/sweep/test_sw_grid_compiled.py`` compares
both on random grids full of ties and on every family's generated files.

Import :data:`AVAILABLE` to know whether numba is installed.
"""

from __future__ import annotations

import heapq
import math

import numpy as np

from navfusion.jit import AVAILABLE, njit  # noqa: F401 (AVAILABLE: for callers)


@njit(cache=True)
def search(free: np.ndarray, si: int, sj: int, gi: int, gj: int, steps: np.ndarray,
           weights: np.ndarray, hyp: np.ndarray, cost: np.ndarray,
           use_cost: bool) -> np.ndarray:
    """The cells (n, 2) of the A* path from (si, sj) to (gi, gj) over ``free`` (bool, rows x
    columns), empty if there is none.

    Args:
        steps: (8, 2) neighbour offsets (row, column), in the Python's order.
        weights: (8,) their step lengths (cells).
        hyp: ``hyp[abs(di), abs(dj)]`` = ``math.hypot(di, dj)`` for every offset from the goal.
        cost: per-cell factor (float64, the grid's shape) when ``use_cost``.
    """
    ny, nx = free.shape
    g = np.full((ny, nx), np.inf)
    g[si, sj] = 0.0
    came = np.full((ny, nx, 2), -1, dtype=np.int64)
    done = np.zeros((ny, nx), dtype=np.bool_)
    heap = [(hyp[abs(si - gi), abs(sj - gj)], 0.0, si, sj)]
    while len(heap) > 0:
        _, gc, ci, cj = heapq.heappop(heap)
        if done[ci, cj]:
            continue
        if ci == gi and cj == gj:
            n = 1
            i, j = ci, cj
            while came[i, j, 0] >= 0:
                i, j = came[i, j, 0], came[i, j, 1]
                n += 1
            out = np.empty((n, 2), dtype=np.int64)
            i, j = ci, cj
            for k in range(n - 1, -1, -1):
                out[k, 0] = i
                out[k, 1] = j
                if k:
                    i, j = came[i, j, 0], came[i, j, 1]
            return out
        done[ci, cj] = True
        for s in range(steps.shape[0]):
            di = steps[s, 0]
            dj = steps[s, 1]
            ni = ci + di
            nj = cj + dj
            if not (0 <= ni < ny and 0 <= nj < nx) or not free[ni, nj]:
                continue
            if di != 0 and dj != 0 and not (free[ci + di, cj] and free[ci, cj + dj]):
                continue
            w = weights[s]
            if use_cost:
                ng = gc + w * 0.5 * (cost[ci, cj] + cost[ni, nj])
            else:
                ng = gc + w
            if ng < g[ni, nj]:
                g[ni, nj] = ng
                came[ni, nj, 0] = ci
                came[ni, nj, 1] = cj
                heapq.heappush(heap, (ng + hyp[abs(ni - gi), abs(nj - gj)], ng, ni, nj))
    return np.empty((0, 2), dtype=np.int64)


@njit(cache=True)
def clearance_grid(xs: np.ndarray, ys: np.ndarray, segs: np.ndarray,
                   circs: np.ndarray) -> np.ndarray:
    """:func:`navfusion.worldgen.grid.clearance_at` over the grid of cell centres ``xs``
    (columns) x ``ys`` (rows) (m): the numpy path's arithmetic per cell, segment by segment
    then circle by circle."""
    out = np.full((ys.shape[0], xs.shape[0]), np.inf)
    for i in range(ys.shape[0]):
        y = ys[i]
        for j in range(xs.shape[0]):
            x = xs[j]
            best = out[i, j]
            for k in range(segs.shape[0]):
                x1 = segs[k, 0]
                y1 = segs[k, 1]
                ex = segs[k, 2] - x1
                ey = segs[k, 3] - y1
                l2 = max(ex * ex + ey * ey, 1e-18)
                u = ((x - x1) * ex + (y - y1) * ey) / l2
                if u < 0.0:  # np.clip(u, 0, 1)
                    u = 0.0
                elif u > 1.0:
                    u = 1.0
                d = math.hypot(x - (x1 + u * ex), y - (y1 + u * ey))
                if d < best:
                    best = d
            for k in range(circs.shape[0]):
                d = math.hypot(x - circs[k, 0], y - circs[k, 1]) - circs[k, 2]
                if d < 0.0:
                    d = 0.0
                if d < best:
                    best = d
            out[i, j] = best
    return out


@njit(cache=True)
def _line_free(free: np.ndarray, ai: int, aj: int, bi: int, bj: int,
               hyp: np.ndarray) -> bool:
    """:func:`navfusion.worldgen.grid.line_free` (``hyp``: CPython's hypot of the offsets;
    the samples are ``np.linspace``'s: k x (1 / n), the last exactly 1)."""
    n = max(1, int(4 * hyp[abs(bi - ai), abs(bj - aj)]))
    step = 1.0 / n
    for k in range(n + 1):
        t = 1.0 if k == n else k * step
        i = int(np.rint(ai + t * (bi - ai)))
        j = int(np.rint(aj + t * (bj - aj)))
        if not free[i, j]:
            return False
    return True


@njit(cache=True)
def shortcut_indices(free: np.ndarray, path: np.ndarray, hyp: np.ndarray) -> np.ndarray:
    """The indices into ``path`` ((n, 2) cells) that :func:`navfusion.worldgen.grid.shortcut`
    keeps: the farthest line of sight from each kept cell, greedily."""
    n = path.shape[0]
    out = np.empty(n, dtype=np.int64)
    out[0] = 0
    c = 1
    k = 0
    while k < n - 1:
        nxt = k + 1
        for m in range(n - 1, k + 1, -1):
            if _line_free(free, path[k, 0], path[k, 1], path[m, 0], path[m, 1], hyp):
                nxt = m
                break
        out[c] = nxt
        c += 1
        k = nxt
    return out[:c]


_HYPOT = np.zeros((0, 0))
"""The table :func:`hypot_table` slices, grown as grids need (one per process)."""


def hypot_table(shape: tuple[int, int], goal: tuple[int, int]) -> np.ndarray:
    """``math.hypot(a, b)`` (CPython's) at ``[a, b]`` for every offset a grid of ``shape``
    (rows, columns) has from ``goal``."""
    global _HYPOT
    na = max(goal[0], shape[0] - 1 - goal[0]) + 1
    nb = max(goal[1], shape[1] - 1 - goal[1]) + 1
    table = _HYPOT  # this one: another thread may swap the module's for a bigger one
    if na > table.shape[0] or nb > table.shape[1]:
        na2, nb2 = max(na, table.shape[0]), max(nb, table.shape[1])
        hyp = math.hypot
        table = np.array([[hyp(a, b) for b in range(nb2)] for a in range(na2)], dtype=float)
        _HYPOT = table
    return table[:na, :nb]


def astar_compiled(free: np.ndarray, start: tuple[int, int], goal: tuple[int, int],
                   steps: list[tuple[int, int, float]],
                   cost: np.ndarray | None = None) -> list | None:
    """:func:`navfusion.worldgen.grid.astar`'s cells (a list of (row, column)) or None, by
    :func:`search`; ``steps``: the Python's (di, dj, weight) list. ``cost`` must be None or
    float64."""
    fr = np.ascontiguousarray(free, dtype=np.bool_)
    st = np.array([(di, dj) for di, dj, _ in steps], dtype=np.int64)
    wt = np.array([w for _, _, w in steps], dtype=float)
    use_cost = cost is not None
    c = np.ascontiguousarray(cost) if cost is not None else np.zeros((1, 1))
    cells = search(fr, int(start[0]), int(start[1]), int(goal[0]), int(goal[1]), st, wt,
                   hypot_table(fr.shape, goal), c, use_cost)
    if not len(cells):
        return None
    return [(i, j) for i, j in cells.tolist()]


def shortcut_compiled(free: np.ndarray, path: list) -> list:
    """:func:`navfusion.worldgen.grid.shortcut`'s corners (a list of path cells) by
    :func:`shortcut_indices`."""
    fr = np.ascontiguousarray(free, dtype=np.bool_)
    cells = np.array(path, dtype=np.int64).reshape(-1, 2)
    keep = shortcut_indices(fr, cells, hypot_table(fr.shape, (0, 0)))
    return [path[k] for k in keep.tolist()]
