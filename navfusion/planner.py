"""The global planner on an ARIA map: an inflated occupancy grid, a clearance-weighted A*, and a
path of corner points (m, world = map frame). Pure numpy and the grid A* of
:mod:`navfusion.worldgen.grid`, no I/O (docs/maps.md).

* **Grid**: cells of :data:`CELL_M`. The map's lines, box obstacles and point cloud (each point a
  disc, as the mock sees it) are drawn in, and so are the ``ForbiddenLine`` s and
  ``ForbiddenArea`` s: navigation must not cross or enter them, though a simulator lets a body
  through (MobileSim does). Extra obstacles (sonar echoes the map does not show) are added with
  :meth:`GlobalPlanner.block`.
* **Inflation**: a cell is *closed* if an obstacle is nearer than ``inflate_m`` (half the
  robot's width plus a margin: the body driving along the path fits); the clearance is an
  8-neighbour chamfer distance, exact to a few per cent.
* **Cost**: a step costs its length times ``1 + weight * (1 - clearance / comfort_m)`` while the
  clearance is under ``comfort_m``: the path keeps to the middle of doors and corridors
  instead of grazing the jambs.
* **Path**: A* over 8 neighbours (no corner cutting), then greedy string pulling over cells
  with at least ``comfort_m`` clearance (or the A* cells themselves where it is tighter), so
  the corners are few and a straight run never shaves a wall.

:mod:`navfusion.route` turns the path into the moving goal of the fused loop.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from navfusion.worldgen.grid import astar, line_free

CELL_M = 0.1
"""Grid cell (m)."""

SQRT2 = math.sqrt(2.0)


@dataclass(frozen=True)
class MapGeometry:
    """What the planner plans around (m): solid segments (N, 4) and discs (M, 3), forbidden
    lines (K, 4) and forbidden polygons (each a list of corners)."""

    segments: np.ndarray
    circles: np.ndarray
    forbidden_lines: np.ndarray
    forbidden_areas: tuple[tuple[tuple[float, float], ...], ...]
    bounds: tuple[float, float, float, float]


def geometry_of_map(amap) -> MapGeometry:  # noqa: ANN001 (an AriaMap; the format is the mock's)
    """The planner's view of an :class:`~firmware_mock.aria_map.AriaMap`."""
    from firmware_mock.aria_map import map_circles_m, map_segments_m

    b = amap.bounds_m() or (0.0, 0.0, 1.0, 1.0)
    return MapGeometry(
        map_segments_m(amap), map_circles_m(amap),
        np.array(amap.forbidden_lines_m(), float).reshape(-1, 4),
        tuple(tuple(a) for a in amap.forbidden_areas_m()), b,
    )


def _draw_segments(occ: np.ndarray, x0: float, y0: float, cell: float, segs: np.ndarray) -> None:
    """Mark the cells every segment (m) passes through (sampled at a quarter cell)."""
    ny, nx = occ.shape
    for x1, y1, x2, y2 in np.asarray(segs, float).reshape(-1, 4):
        n = max(2, int(math.hypot(x2 - x1, y2 - y1) / (0.25 * cell)) + 2)
        t = np.linspace(0.0, 1.0, n)
        j = np.floor((x1 + t * (x2 - x1) - x0) / cell).astype(int)
        i = np.floor((y1 + t * (y2 - y1) - y0) / cell).astype(int)
        ok = (i >= 0) & (i < ny) & (j >= 0) & (j < nx)
        occ[i[ok], j[ok]] = True


def _draw_discs(occ: np.ndarray, x0: float, y0: float, cell: float, circ: np.ndarray) -> None:
    """Mark the cells whose centre lies inside a disc (m), and the cell of every centre."""
    ny, nx = occ.shape
    c = np.asarray(circ, float).reshape(-1, 3)
    if not len(c):
        return
    j = np.floor((c[:, 0] - x0) / cell).astype(int)
    i = np.floor((c[:, 1] - y0) / cell).astype(int)
    ok = (i >= 0) & (i < ny) & (j >= 0) & (j < nx)
    occ[i[ok], j[ok]] = True
    for cx, cy, r in c[c[:, 2] > cell / 2]:  # big discs: fill them
        jj, ii = np.meshgrid(np.arange(nx), np.arange(ny))
        inside = np.hypot(x0 + (jj + 0.5) * cell - cx, y0 + (ii + 0.5) * cell - cy) <= r
        occ |= inside


def _fill_polygon(occ: np.ndarray, x0: float, y0: float, cell: float,
                  poly: Sequence[tuple[float, float]]) -> None:
    """Mark the cells whose centre is inside the polygon (m), and its outline."""
    ny, nx = occ.shape
    xs = x0 + (np.arange(nx) + 0.5) * cell
    ys = y0 + (np.arange(ny) + 0.5) * cell
    X, Y = np.meshgrid(xs, ys)
    inside = np.zeros_like(occ)
    n = len(poly)
    for k in range(n):  # even-odd rule
        (ax, ay), (bx, by) = poly[k], poly[(k + 1) % n]
        crosses = (ay > Y) != (by > Y)
        with np.errstate(divide="ignore", invalid="ignore"):
            xint = ax + (Y - ay) * (bx - ax) / (by - ay)
        inside ^= crosses & (X < xint)
    occ |= inside
    _draw_segments(occ, x0, y0, cell, np.array(
        [(*poly[k], *poly[(k + 1) % n]) for k in range(n)], float))


def chamfer(occ: np.ndarray, cell: float, cap_m: float) -> np.ndarray:
    """Distance (m) from each cell centre to the nearest occupied cell (0 on one), by the
    two-pass 8-neighbour chamfer transform (1, sqrt 2), capped at ``cap_m`` (m)."""
    big = cap_m / cell + 2.0
    d = np.where(occ, 0.0, big)
    ny, nx = d.shape
    # row sweeps are vectorised across columns; each row depends on the previous one
    for i in range(ny):
        if i:
            prev = d[i - 1]
            d[i] = np.minimum(d[i], prev + 1.0)
            d[i, 1:] = np.minimum(d[i, 1:], prev[:-1] + SQRT2)
            d[i, :-1] = np.minimum(d[i, :-1], prev[1:] + SQRT2)
        row = d[i]
        for j in range(1, nx):
            if row[j - 1] + 1.0 < row[j]:
                row[j] = row[j - 1] + 1.0
    for i in range(ny - 1, -1, -1):
        if i < ny - 1:
            nxt = d[i + 1]
            d[i] = np.minimum(d[i], nxt + 1.0)
            d[i, 1:] = np.minimum(d[i, 1:], nxt[:-1] + SQRT2)
            d[i, :-1] = np.minimum(d[i, :-1], nxt[1:] + SQRT2)
        row = d[i]
        for j in range(nx - 2, -1, -1):
            if row[j + 1] + 1.0 < row[j]:
                row[j] = row[j + 1] + 1.0
    return np.minimum(d * cell, cap_m)


class GlobalPlanner:
    """Plans on one map. Build once per run (the grid of an office takes well under a second);
    :meth:`plan` as often as the route needs.

    Args:
        geom: the map's obstacles and forbidden zones (:func:`geometry_of_map`).
        inflate_m: closed within this distance (m) of an obstacle (robot half-width + margin).
        comfort_m: clearance (m) beyond which a cell costs nothing extra.
        weight: extra cost factor at zero clearance (dimensionless).
        cell: grid cell (m).
        pad_m: the grid reaches this far (m) beyond the map's bounds.
    """

    def __init__(self, geom: MapGeometry, *, inflate_m: float, comfort_m: float = 0.9,
                 weight: float = 3.0, cell: float = CELL_M, pad_m: float = 1.0) -> None:
        self.geom, self.inflate_m, self.comfort_m = geom, float(inflate_m), float(comfort_m)
        self.weight, self.cell = float(weight), float(cell)
        xmin, ymin, xmax, ymax = geom.bounds
        self.x0, self.y0 = xmin - pad_m, ymin - pad_m
        nx = max(1, math.ceil((xmax - xmin + 2 * pad_m) / cell))
        ny = max(1, math.ceil((ymax - ymin + 2 * pad_m) / cell))
        occ = np.zeros((ny, nx), bool)
        _draw_segments(occ, self.x0, self.y0, cell, geom.segments)
        _draw_discs(occ, self.x0, self.y0, cell, geom.circles)
        _draw_segments(occ, self.x0, self.y0, cell, geom.forbidden_lines)
        for poly in geom.forbidden_areas:
            _fill_polygon(occ, self.x0, self.y0, cell, poly)
        self.static = occ
        self.blocked = np.zeros_like(occ)
        self._update()

    def _update(self) -> None:
        occ = self.static | self.blocked
        # a cell's centre is up to half a diagonal from an obstacle inside a marked cell
        self.clear = np.maximum(chamfer(occ, self.cell, self.comfort_m + self.cell)
                                - self.cell * SQRT2 / 2, 0.0)
        self.free = self.clear >= self.inflate_m
        short = np.clip(1.0 - self.clear / self.comfort_m, 0.0, 1.0)
        self.cost = 1.0 + self.weight * short
        self.comfort = self.clear >= self.comfort_m

    # ------------------------------------------------------------------ cells and points
    def index(self, x: float, y: float) -> tuple[int, int]:
        """(row, column) of the cell holding (x, y) (m), clipped to the grid."""
        ny, nx = self.free.shape
        i = int(np.clip((y - self.y0) // self.cell, 0, ny - 1))
        j = int(np.clip((x - self.x0) // self.cell, 0, nx - 1))
        return i, j

    def centre(self, i: int, j: int) -> tuple[float, float]:
        """Centre (m) of cell (i, j)."""
        return self.x0 + (j + 0.5) * self.cell, self.y0 + (i + 0.5) * self.cell

    def nearest_free(self, x: float, y: float, max_m: float = 1.5) -> tuple[int, int] | None:
        """The free cell nearest (x, y) within ``max_m`` (m), or None."""
        i, j = self.index(x, y)
        if self.free[i, j]:
            return i, j
        k = int(max_m / self.cell)
        ny, nx = self.free.shape
        i0, i1, j0, j1 = max(0, i - k), min(ny, i + k + 1), max(0, j - k), min(nx, j + k + 1)
        ii, jj = np.nonzero(self.free[i0:i1, j0:j1])
        if not len(ii):
            return None
        d = (ii + i0 - i) ** 2 + (jj + j0 - j) ** 2
        n = int(np.argmin(d))
        if d[n] > k * k:
            return None
        return int(ii[n] + i0), int(jj[n] + j0)

    def block(self, points: Iterable[tuple[float, float]], radius_m: float = 0.1) -> int:
        """Add obstacles the map does not show (m, e.g. sonar echoes); returns how many cells
        changed. Takes effect at the next :meth:`plan`."""
        pts = np.array(list(points), float).reshape(-1, 2)
        if not len(pts):
            return 0
        before = int(self.blocked.sum())
        _draw_discs(self.blocked, self.x0, self.y0, self.cell,
                    np.column_stack((pts, np.full(len(pts), radius_m))))
        changed = int(self.blocked.sum()) - before
        if changed:
            self._update()
        return changed

    def clear_blocks(self) -> None:
        """Forget every :meth:`block` (the map alone again)."""
        if self.blocked.any():
            self.blocked[:] = False
            self._update()

    # ------------------------------------------------------------------ planning
    def plan(self, start: tuple[float, float], goal: tuple[float, float]
             ) -> list[tuple[float, float]] | None:
        """Corner points (m) of a path from ``start`` to ``goal``, both included, or None if
        the goal cannot be reached. A start or goal inside the inflated zone (a robot parked
        near a wall, a goal by a table) starts from / ends at the nearest free cell."""
        s = self.nearest_free(*start)
        g = self.nearest_free(*goal)
        if s is None or g is None:
            return None
        cells = self._astar(s, g)
        if cells is None:
            return None
        corners = self._pull(cells)
        pts = [self.centre(i, j) for i, j in corners[1:-1]]
        return [(float(start[0]), float(start[1])), *pts, (float(goal[0]), float(goal[1]))]

    def _astar(self, start: tuple[int, int], goal: tuple[int, int]) -> list | None:
        return astar(self.free, start, goal, self.cost)

    def _pull(self, path: list) -> list:
        """Greedy string pulling: from each kept cell, the last cell of the unbroken run of
        later cells in straight sight over comfortable cells (A* cells count as such)."""
        out = [path[0]]
        k = 0
        ok = self.comfort.copy()
        for i, j in path:  # the A* cells themselves are always acceptable
            ok[i, j] = True
        while k < len(path) - 1:
            nxt = k + 1
            # forward until the sight line first fails (linear, not quadratic, in the length)
            for m in range(k + 2, len(path)):
                if not (line_free(ok, path[k], path[m]) and line_free(self.free, path[k],
                                                                       path[m])):
                    break
                nxt = m
            out.append(path[nxt])
            k = nxt
        return out

    def path_clear(self, path: Sequence[tuple[float, float]], margin_m: float = 0.0) -> bool:
        """True if every cell the polyline (m) passes has at least ``inflate_m - margin_m``
        clearance (after :meth:`block`)."""
        for a, b in zip(path[:-1], path[1:], strict=False):
            n = max(2, int(math.dist(a, b) / (0.5 * self.cell)) + 2)
            for t in np.linspace(0.0, 1.0, n):
                i, j = self.index(a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]))
                if self.clear[i, j] < self.inflate_m - margin_m:
                    return False
        return True


def path_length(path: Sequence[tuple[float, float]]) -> float:
    """Length (m) of a polyline."""
    return float(sum(math.dist(path[k], path[k + 1]) for k in range(len(path) - 1)))
