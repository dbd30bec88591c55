"""Passability and shortest path for a footprint: an occupancy grid, A*, line-of-sight shortcut.

Pure numpy + heapq, no I/O; with numba installed the clearance grid, the search and the
shortcut run as compiled twins with the same numbers and cells
(:mod:`navfusion.worldgen.grid_compiled`, picked by :func:`navfusion.kernels.use_compiled`).
What is checked (docs/worlds.md, "What every world passes"):

* a cell is **free** if its centre is at least ``pass_radius`` (m) from every obstacle: half the
  robot's width plus a margin. A robot driving along its heading sweeps a band that wide, so a
  free path of cells is a passage the footprint fits through (corners of the body can still
  touch a wall in a tight turn: the margin covers a gentle one, not a pivot);
* the start and the goal must be **clear for turning in place**: at least ``turn_radius`` (m),
  the circumscribed radius of the footprint plus the margin, from every obstacle, since the
  robot may pivot there;
* the **shortest path** is the A* path on the 8-connected free grid, shortened by
  line-of-sight shortcuts over free cells; its length (m) is the mission's ``shortest_path_m``.
  It is within a cell or two of the true shortest path of a disc of ``pass_radius``.
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass

import numpy as np

from navfusion.kernels import use_compiled

CELL_M = 0.05
"""Grid resolution (m)."""


@dataclass(frozen=True)
class Grid:
    """A clearance grid: ``clear[i, j]`` is the distance (m) from the centre of cell (i, j) at
    (x0 + (j + 0.5) cell, y0 + (i + 0.5) cell) to the nearest obstacle."""

    x0: float
    y0: float
    cell: float
    clear: np.ndarray

    def index(self, x: float, y: float) -> tuple[int, int]:
        """The (row, column) of the cell holding (x, y) (m)."""
        return int((y - self.y0) // self.cell), int((x - self.x0) // self.cell)

    def centre(self, i: int, j: int) -> tuple[float, float]:
        """Centre (m) of cell (i, j)."""
        return self.x0 + (j + 0.5) * self.cell, self.y0 + (i + 0.5) * self.cell

    def inside(self, i: int, j: int) -> bool:
        """True if (i, j) is a cell of the grid."""
        return 0 <= i < self.clear.shape[0] and 0 <= j < self.clear.shape[1]


def clearance_at(x: np.ndarray, y: np.ndarray, segments: np.ndarray,
                 circles: np.ndarray) -> np.ndarray:
    """Distance (m) from each point (x, y) to the nearest segment / circle surface (0 inside
    a circle), inf without obstacles; ``x``, ``y`` of one shape."""
    best = np.full(np.shape(x), np.inf)
    for x1, y1, x2, y2 in np.asarray(segments, float).reshape(-1, 4):
        ex, ey = x2 - x1, y2 - y1
        l2 = max(ex * ex + ey * ey, 1e-18)
        u = np.clip(((x - x1) * ex + (y - y1) * ey) / l2, 0.0, 1.0)
        np.minimum(best, np.hypot(x - (x1 + u * ex), y - (y1 + u * ey)), out=best)
    for cx, cy, r in np.asarray(circles, float).reshape(-1, 3):
        np.minimum(best, np.maximum(np.hypot(x - cx, y - cy) - r, 0.0), out=best)
    return best


def build_grid(segments: np.ndarray, circles: np.ndarray,
               bounds: tuple[float, float, float, float], cell: float = CELL_M) -> Grid:
    """The clearance grid over ``bounds`` = (xmin, ymin, xmax, ymax) (m)."""
    xmin, ymin, xmax, ymax = bounds
    nx = max(1, math.ceil((xmax - xmin) / cell))
    ny = max(1, math.ceil((ymax - ymin) / cell))
    xs = xmin + (np.arange(nx) + 0.5) * cell
    ys = ymin + (np.arange(ny) + 0.5) * cell
    if use_compiled():  # the same numbers (navfusion/worldgen/grid_compiled.py)
        from navfusion.worldgen.grid_compiled import clearance_grid

        return Grid(xmin, ymin, cell, clearance_grid(
            xs, ys, np.ascontiguousarray(segments, dtype=float).reshape(-1, 4),
            np.ascontiguousarray(circles, dtype=float).reshape(-1, 3)))
    X, Y = np.meshgrid(xs, ys)
    return Grid(xmin, ymin, cell, clearance_at(X, Y, segments, circles))


_STEPS = [(di, dj, math.hypot(di, dj)) for di in (-1, 0, 1) for dj in (-1, 0, 1) if di or dj]


def astar(
    free: np.ndarray, start: tuple[int, int], goal: tuple[int, int],
    cost: np.ndarray | None = None,
) -> list | None:
    """Cells of a shortest 8-connected path over ``free`` (bool grid) from start to goal
    (both free), or None if there is none. Diagonal moves may not cut a blocked corner.
    ``cost``: a per-cell factor >= 1 on each step (the mean of its two cells), None = 1; the
    straight-line heuristic stays admissible.

    With the compiled kernels (:func:`navfusion.kernels.use_compiled`; a float64 ``cost`` or
    none) the search runs in navfusion/worldgen/grid_compiled.py: the same cells, ties
    included."""
    if use_compiled() and (cost is None or np.asarray(cost).dtype == np.float64):
        from navfusion.worldgen.grid_compiled import astar_compiled

        return astar_compiled(free, start, goal, _STEPS, cost)
    return _astar_python(free, start, goal, cost)


def _astar_python(
    free: np.ndarray, start: tuple[int, int], goal: tuple[int, int], cost: np.ndarray | None,
) -> list | None:
    ny, nx = free.shape
    gi, gj = goal
    g = {start: 0.0}
    came: dict[tuple[int, int], tuple[int, int]] = {}
    heap = [(math.hypot(start[0] - gi, start[1] - gj), 0.0, start)]
    done = set()
    while heap:
        _, gc, cur = heapq.heappop(heap)
        if cur in done:
            continue
        if cur == goal:
            path = [cur]
            while cur in came:
                cur = came[cur]
                path.append(cur)
            return path[::-1]
        done.add(cur)
        ci, cj = cur
        for di, dj, w in _STEPS:
            ni, nj = ci + di, cj + dj
            if not (0 <= ni < ny and 0 <= nj < nx) or not free[ni, nj]:
                continue
            if di and dj and not (free[ci + di, cj] and free[ci, cj + dj]):
                continue
            ng = gc + (w if cost is None else w * 0.5 * (cost[ci, cj] + cost[ni, nj]))
            if ng < g.get((ni, nj), math.inf):
                g[(ni, nj)] = ng
                came[(ni, nj)] = cur
                heapq.heappush(heap, (ng + math.hypot(ni - gi, nj - gj), ng, (ni, nj)))
    return None


def line_free(free: np.ndarray, a: tuple[int, int], b: tuple[int, int]) -> bool:
    """True if every cell the straight line between cell centres a and b passes is free
    (sampled at a quarter cell)."""
    n = max(1, int(4 * math.hypot(b[0] - a[0], b[1] - a[1])))
    t = np.linspace(0.0, 1.0, n + 1)
    ii = np.rint(a[0] + t * (b[0] - a[0])).astype(int)
    jj = np.rint(a[1] + t * (b[1] - a[1])).astype(int)
    return bool(free[ii, jj].all())


def shortcut(free: np.ndarray, path: list) -> list:
    """``path`` with every run of cells replaced by the farthest straight line of sight
    (greedy string pulling): corners only where an obstacle forces one. Compiled (the same
    corners) when :func:`navfusion.kernels.use_compiled` says so."""
    if use_compiled():
        from navfusion.worldgen.grid_compiled import shortcut_compiled

        return shortcut_compiled(free, path)
    out = [path[0]]
    k = 0
    while k < len(path) - 1:
        nxt = k + 1
        for m in range(len(path) - 1, k + 1, -1):
            if line_free(free, path[k], path[m]):
                nxt = m
                break
        out.append(path[nxt])
        k = nxt
    return out


@dataclass(frozen=True)
class PathCheck:
    """Result of :func:`check_passage`: ``ok`` and why not (``problem``), the shortest path
    length (m) and its corner points (m)."""

    ok: bool
    problem: str | None
    length_m: float | None
    points: tuple[tuple[float, float], ...] = ()


def check_passage(
    segments: np.ndarray, circles: np.ndarray, start: tuple[float, float],
    goal: tuple[float, float], *, pass_radius: float, turn_radius: float,
    bounds: tuple[float, float, float, float], cell: float = CELL_M,
) -> PathCheck:
    """Check start and goal clear for a pivot (``turn_radius``, m) and a passage for a band of
    half-width ``pass_radius`` (m) between them inside ``bounds`` (m); measure its length."""
    for name, (x, y) in (("start", start), ("goal", goal)):
        c = float(clearance_at(np.array(x), np.array(y), segments, circles))
        if c < turn_radius:
            return PathCheck(False, f"{name} ({x:.2f}, {y:.2f}) is {c:.2f} m from an obstacle "
                             f"(< {turn_radius:.2f} m to turn in place)", None)
    grid = build_grid(segments, circles, bounds, cell)
    free = grid.clear >= pass_radius
    s, g = grid.index(*start), grid.index(*goal)
    if not (grid.inside(*s) and grid.inside(*g)):
        return PathCheck(False, "start or goal outside the world's bounds", None)
    cells = astar(free, s, g)
    if cells is None:
        return PathCheck(False, f"no passage {2 * pass_radius:.2f} m wide from start to goal",
                         None)
    corners = shortcut(free, cells)
    pts = [start, *(grid.centre(i, j) for i, j in corners[1:-1]), goal]
    length = sum(math.dist(pts[k], pts[k + 1]) for k in range(len(pts) - 1))
    return PathCheck(True, None, length, tuple(pts))
