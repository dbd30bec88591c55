"""The likelihood field of a map: distance (m) from any point to the nearest obstacle, on a grid.

The sonar model (:mod:`navfusion.localise.beam`) asks it for the distance at the end point of
every ray of every particle, so a lookup must be one array index: the field is precomputed once
per map. Built from the map's segments and discs (m), rasterised at ``res_m`` and distance
transformed exactly up to ``cap_m`` (a separable squared-distance transform with a bounded
window: the beam model's Gaussian is flat beyond a metre, so farther distances read ``cap_m``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class LikelihoodField:
    """Distance-to-nearest-obstacle grid.

    Attributes:
        x0, y0: world position (m) of the lower-left corner of cell (0, 0).
        res_m: cell size (m).
        dist: (rows, cols) distance (m) from each cell centre to the nearest occupied cell
            centre, at most ``cap_m``; row = y, column = x; the outermost cells read
            ``cap_m`` (a lookup off the grid lands on them).
        cap_m: the largest distance stored (m); also what a point off the grid reads.
    """

    x0: float
    y0: float
    res_m: float
    dist: np.ndarray
    cap_m: float

    @classmethod
    def build(cls, segments: np.ndarray, circles: np.ndarray, res_m: float = 0.05,
              cap_m: float = 1.0, margin_m: float = 1.0) -> LikelihoodField:
        """The field of (N, 4) segments x1, y1, x2, y2 and (M, 3) discs cx, cy, r (m)."""
        segments = np.asarray(segments, float).reshape(-1, 4)
        circles = np.asarray(circles, float).reshape(-1, 3)
        pts = _surface_points(segments, circles, res_m / 2.0)
        if not len(pts):
            raise ValueError("a likelihood field needs at least one obstacle")
        x0, y0 = pts[:, 0].min() - margin_m, pts[:, 1].min() - margin_m
        cols = int(math.ceil((pts[:, 0].max() + margin_m - x0) / res_m)) + 1
        rows = int(math.ceil((pts[:, 1].max() + margin_m - y0) / res_m)) + 1
        occ = np.zeros((rows, cols), bool)
        occ[((pts[:, 1] - y0) / res_m).astype(int), ((pts[:, 0] - x0) / res_m).astype(int)] = True
        dist = _capped_edt(occ, cap_m / res_m) * res_m
        # a ring of cap cells round the grid: a lookup clips its index onto it (no mask)
        dist[0, :] = dist[-1, :] = dist[:, 0] = dist[:, -1] = cap_m
        return cls(float(x0), float(y0), res_m, dist, cap_m)

    def distance(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Distance (m) to the nearest obstacle at points x, y (m, any shape); ``cap_m`` off
        the grid."""
        r, c = self.dist.shape
        inv = 1.0 / self.res_m
        ix = np.clip((np.asarray(x) - self.x0) * inv, 0, c - 1).astype(np.intp)
        iy = np.clip((np.asarray(y) - self.y0) * inv, 0, r - 1).astype(np.intp)
        return self.dist.ravel().take(iy * c + ix)

    def cell_centres(self, min_clearance_m: float) -> np.ndarray:
        """(K, 2) centres (m) of the cells at least ``min_clearance_m`` from every obstacle
        and inside the obstacles' bounding box (where a lost robot may be)."""
        iy, ix = np.nonzero(self.dist >= min_clearance_m)
        x = self.x0 + (ix + 0.5) * self.res_m
        y = self.y0 + (iy + 0.5) * self.res_m
        occ_y, occ_x = np.nonzero(self.dist == 0.0)
        lo_x, hi_x = self.x0 + occ_x.min() * self.res_m, self.x0 + (occ_x.max() + 1) * self.res_m
        lo_y, hi_y = self.y0 + occ_y.min() * self.res_m, self.y0 + (occ_y.max() + 1) * self.res_m
        keep = (x > lo_x) & (x < hi_x) & (y > lo_y) & (y < hi_y)
        return np.column_stack((x[keep], y[keep]))


def _surface_points(segments: np.ndarray, circles: np.ndarray, step_m: float) -> np.ndarray:
    """Points (m) every ``step_m`` along the segments and round the discs' rims."""
    out = [np.zeros((0, 2))]
    for x1, y1, x2, y2 in segments:
        n = int(math.ceil(math.hypot(x2 - x1, y2 - y1) / step_m)) + 1
        t = np.linspace(0.0, 1.0, n)
        out.append(np.column_stack((x1 + t * (x2 - x1), y1 + t * (y2 - y1))))
    for cx, cy, r in circles:
        n = max(1, int(math.ceil(math.tau * r / step_m)))
        a = np.linspace(0.0, math.tau, n, endpoint=False)
        out.append(np.column_stack((cx + r * np.cos(a), cy + r * np.sin(a))) if n > 1
                   else np.array([[cx, cy]]))
    return np.concatenate(out)


def _capped_edt(occ: np.ndarray, cap_cells: float) -> np.ndarray:
    """Euclidean distance (cells) from each cell to the nearest True cell, exact up to
    ``cap_cells`` and ``cap_cells`` beyond: the column pass then the row pass of the
    separable transform, each a minimum over a window of +-R shifts (R = ceil(cap))."""
    rows, cols = occ.shape
    big = float(cap_cells) ** 2 + 1.0
    rr = int(math.ceil(cap_cells))
    pad = np.zeros((rows + 2 * rr, cols), bool)
    pad[rr:rr + rows] = occ
    g2 = np.full((rows, cols), big)
    for k in range(-rr, rr + 1):  # vertical distance to the nearest occupied cell, squared
        g2 = np.where(pad[rr + k:rr + k + rows], np.minimum(g2, k * k), g2)
    padg = np.full((rows, cols + 2 * rr), big)
    padg[:, rr:rr + cols] = g2
    d2 = g2.copy()
    for k in range(-rr, rr + 1):
        if k:
            np.minimum(d2, padg[:, rr + k:rr + k + cols] + k * k, out=d2)
    return np.minimum(np.sqrt(d2), cap_cells)
