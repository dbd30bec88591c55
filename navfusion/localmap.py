"""A local occupancy grid from the sonar ring, in the odometry frame (m, rad; numpy).

A consumer of the observation bundle (docs/architecture.md "A sensor source"): each cycle the
readings that arrived with the SIP (``state.sonar_new``, not stale) are folded into a log-odds
grid with the sonar cone model (docs/planner.md):

* the transducer's 30 deg cone (half-angle ``cone_half_angle_rad``) around its mounting pose
  (from the model) at the robot pose of capture;
* cells of the cone nearer than ``r - band_m`` gain ``l_free`` (free space: the first echo
  came from farther away);
* cells of the cone within ``band_m`` of the range r gain ``l_occ`` weighted by how near the
  axis they lie (1 on the axis, ``edge_weight`` at the cone's edge: the echo is somewhere on
  the arc, most likely near the axis) and shared along the arc: times
  min(1, ``arc_ref_m`` / arc length), so a far echo (a wide arc) marks each cell less than a
  near one (Elfes' and Moravec's sonar model). A doorway seen from afar between two jambs
  is then weakly marked, and carved open once a cone fits through it;
* a reading at or beyond ``max_range_m - no_echo_tol_m`` (no echo) carves free space up to
  ``use_range_m`` and marks nothing; a reading below ``min_range_m`` (blanked) is skipped;
* ranges beyond ``use_range_m`` are clipped to it for the free carving and mark nothing
  (a far echo's arc is too wide to be worth a cell).

Log-odds are clamped to [-``l_clamp``, ``l_clamp``] so that the map forgets (a cell seen free
many times becomes occupied after a few echoes, and back). The window is robot-centred with
bounded memory: ``size`` x ``size`` cells of ``cell_m``; once the robot is more than
``shift_m`` from the window's centre the grid is shifted by whole cells (what leaves is
forgotten, what enters is unknown, 0).

The cones' cells are evaluated by numpy, or by a compiled kernel giving the same grid bit for
bit (:mod:`navfusion.localmap_compiled`, the ``fast`` extra), as the one switch
:func:`navfusion.kernels.use_compiled` says when the map is built.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from navfusion.kernels import use_compiled
from p2dx.conventions import SONAR_MAX_RANGE_M, SONAR_MIN_RANGE_M
from p2dx.params import SonarPose


@dataclass(frozen=True, slots=True)
class MapConfig:
    """Grid geometry (m, cells) and the sonar model's constants (log-odds, m, rad)."""

    cell_m: float = 0.1
    size: int = 128
    shift_m: float = 1.5
    cone_half_angle_rad: float = math.radians(15.0)
    band_m: float = 0.1
    use_range_m: float = 3.0
    min_range_m: float = SONAR_MIN_RANGE_M
    max_range_m: float = SONAR_MAX_RANGE_M
    no_echo_tol_m: float = 0.02
    l_occ: float = 0.9
    l_free: float = -0.4
    l_clamp: float = 4.0
    edge_weight: float = 0.3
    arc_ref_m: float = 0.4


class LocalMap:
    """The rolling log-odds grid. ``logodds[i, j]`` is cell row i (y), column j (x), whose
    lower-left corner is at (x0 + j cell, y0 + i cell) in the odometry frame (m)."""

    def __init__(self, config: MapConfig | None = None, compiled: bool | None = None) -> None:
        self.config = config if config is not None else MapConfig()
        self.compiled = use_compiled(compiled)
        """Cones evaluated by the compiled kernel (None: the switch decides)."""
        self._k32: np.ndarray | None = None
        n = self.config.size
        self.logodds = np.zeros((n, n), dtype=np.float32)
        self.x0 = -0.5 * n * self.config.cell_m
        self.y0 = -0.5 * n * self.config.cell_m
        self.version = 0  # bumped by every change

    def reset(self) -> None:
        """Forget everything (every cell unknown) and centre the window on the origin."""
        self.logodds[:] = 0.0
        n = self.config.size
        self.x0 = self.y0 = -0.5 * n * self.config.cell_m
        self.version += 1

    # -- geometry --------------------------------------------------------------------------

    def index(self, x: float, y: float) -> tuple[int, int]:
        """(row, column) of the cell holding (x, y) (m); may lie outside the window."""
        c = self.config.cell_m
        return int(math.floor((y - self.y0) / c)), int(math.floor((x - self.x0) / c))

    def centre(self, i: int, j: int) -> tuple[float, float]:
        """Centre (m) of cell (i, j)."""
        c = self.config.cell_m
        return self.x0 + (j + 0.5) * c, self.y0 + (i + 0.5) * c

    def inside(self, i: int, j: int) -> bool:
        """True if (i, j) is a cell of the window."""
        n = self.config.size
        return 0 <= i < n and 0 <= j < n

    def follow(self, x: float, y: float) -> None:
        """Shift the window by whole cells so that (x, y) (m) is near its centre again, once
        it is more than ``shift_m`` away."""
        c = self.config
        half = 0.5 * c.size * c.cell_m
        dx = x - (self.x0 + half)
        dy = y - (self.y0 + half)
        if abs(dx) <= c.shift_m and abs(dy) <= c.shift_m:
            return
        sj = int(round(dx / c.cell_m))
        si = int(round(dy / c.cell_m))
        self.logodds = _shifted(self.logodds, si, sj)
        self.x0 += sj * c.cell_m
        self.y0 += si * c.cell_m
        self.version += 1

    # -- the sonar model ---------------------------------------------------------------------

    def add_reading(self, pose: tuple[float, float, float], mount: SonarPose, r: float) -> bool:
        """Fold one range ``r`` (m) of the transducer at ``mount`` (robot frame), captured at
        robot pose ``pose`` (x m, y m, theta rad, odometry), into the grid. Returns True if
        any cell changed."""
        return self.add_readings(((pose, mount, r),))

    def add_readings(
        self, readings: Sequence[tuple[tuple[float, float, float], SonarPose, float]]
    ) -> bool:
        """Fold a cycle's readings ((pose, mount, range m) as for :meth:`add_reading`) into
        the grid in one batch (the cells of every cone's bounding box at once). Returns True
        if any cell changed."""
        if self.compiled:
            return self._add_compiled(readings)
        c = self.config
        cell = c.cell_m
        half = c.cone_half_angle_rad
        boxes, params = self._cones(readings)
        if not boxes:
            return False
        # the cells of every cone's bounding box, box after box, row-major within a box, as
        # (row, column) inside the union of the boxes (the only part of the grid that changes)
        bi0 = min(b[0] for b in boxes)
        bi1 = max(b[1] for b in boxes)
        bj0 = min(b[2] for b in boxes)
        bj1 = max(b[3] for b in boxes)
        bw = bj1 - bj0
        local = np.arange((bi1 - bi0) * bw).reshape(bi1 - bi0, bw)
        flat = np.concatenate([local[i0 - bi0:i1 - bi0, j0 - bj0:j1 - bj0].ravel()
                               for i0, i1, j0, j1 in boxes])
        sizes = [(i1 - i0) * (j1 - j0) for i0, i1, j0, j1 in boxes]
        # cell centres in float32, the same values as computed cell by cell
        xc = (self.x0 + (np.arange(bj0, bj1) + 0.5) * cell).astype(np.float32)
        yc = (self.y0 + (np.arange(bi0, bi1) + 0.5) * cell).astype(np.float32)
        p = np.array(params, dtype=np.float32)
        per = np.repeat(p.T, sizes, axis=1)
        dx = xc[flat % bw] - per[0]
        dy = yc[flat // bw] - per[1]
        cs, sn = per[2], per[3]
        along = dx * cs + dy * sn
        across = np.abs(dy * cs - dx * sn)
        d = np.sqrt(dx * dx + dy * dy)
        spread = across / np.maximum(along, 1e-6) * (1.0 / math.tan(half))  # ~ angle / half
        cone = (along > 0.0) & (spread <= 1.0)
        upd = np.where(cone & (d < per[5] - c.band_m), np.float32(c.l_free), np.float32(0.0))
        occ = cone & (per[6] > 0.0) & (np.abs(d - per[4]) <= c.band_m)
        # the echo is one point of the arc: the wider the arc, the less each cell gets
        share = np.minimum(1.0, c.arc_ref_m / (2.0 * half * per[4]))
        upd = np.where(occ, c.l_occ * share * (1.0 - (1.0 - c.edge_weight) * spread), upd)
        if not upd.any():
            return False
        total = np.bincount(flat, weights=upd, minlength=local.size).reshape(local.shape)
        win = self.logodds[bi0:bi1, bj0:bj1]
        np.clip(win + total, -c.l_clamp, c.l_clamp, out=win)
        self.version += 1
        return True

    def _cones(self, readings: Sequence[tuple[tuple[float, float, float], SonarPose, float]]
               ) -> tuple[list[tuple[int, int, int, int]], list[tuple[float, ...]]]:
        """Each reading's cone: its bounding box (i0, i1, j0, j1) (cells, clipped to the
        window) and its parameters (sensor x m, y m, cos and sin of its heading, range m,
        reach m, 1 for an echo else 0); blanked readings and boxes outside are left out."""
        c = self.config
        cell, n = c.cell_m, c.size
        half = c.cone_half_angle_rad
        boxes: list[tuple[int, int, int, int]] = []
        params: list[tuple[float, ...]] = []
        for (x, y, th), mount, r in readings:
            if not r > c.min_range_m:
                continue  # blanked by the ringdown: says nothing about the cone
            ct, st = math.cos(th), math.sin(th)
            sx = x + ct * mount.x_m - st * mount.y_m
            sy = y + st * mount.x_m + ct * mount.y_m
            sh = th + mount.heading_rad
            echo = r < c.max_range_m - c.no_echo_tol_m and r <= c.use_range_m
            reach = min(r, c.use_range_m)
            outer = reach + c.band_m if echo else reach
            xs, ys = [sx], [sy]
            for k in (-1.0, -0.5, 0.0, 0.5, 1.0):
                xs.append(sx + outer * math.cos(sh + k * half))
                ys.append(sy + outer * math.sin(sh + k * half))
            j0 = max(int(math.floor((min(xs) - self.x0) / cell)), 0)
            j1 = min(int(math.floor((max(xs) - self.x0) / cell)) + 1, n)
            i0 = max(int(math.floor((min(ys) - self.y0) / cell)), 0)
            i1 = min(int(math.floor((max(ys) - self.y0) / cell)) + 1, n)
            if i0 >= i1 or j0 >= j1:
                continue
            boxes.append((i0, i1, j0, j1))
            params.append((sx, sy, math.cos(sh), math.sin(sh), r, reach, 1.0 if echo else 0.0))
        return boxes, params

    def _add_compiled(
        self, readings: Sequence[tuple[tuple[float, float, float], SonarPose, float]]
    ) -> bool:
        """:meth:`add_readings` by :func:`navfusion.localmap_compiled.add_readings` (the same
        boxes, the same cells, the same float32 numbers)."""
        if not readings:
            return False
        c = self.config
        if self._k32 is None:  # the Python constants as numpy rounds them (to float32)
            from navfusion import localmap_compiled

            self._lc = localmap_compiled  # kept: an import statement costs ~0.4 us a call
            half = c.cone_half_angle_rad
            self._k32 = np.array([1e-6, 1.0 / math.tan(half), c.band_m, c.l_free, c.l_occ,
                                  1.0 - c.edge_weight, c.arc_ref_m, 2.0 * half],
                                 dtype=np.float32)
            self._geo = np.array([c.cell_m, c.min_range_m, c.max_range_m - c.no_echo_tol_m,
                                  c.use_range_m, c.band_m, half])
        # one flat list read by fromiter: no nested-sequence discovery (a quarter of the cost)
        flat: list[float] = []
        for (x, y, th), m, r in readings:
            flat += (x, y, th, m.x_m, m.y_m, m.heading_rad, r)
        rows = np.fromiter(flat, np.float64, len(flat)).reshape(-1, 7)
        if not self._lc.add_readings(self.logodds, rows, self.x0, self.y0, self._geo, self._k32,
                               c.l_clamp):
            return False
        self.version += 1
        return True

    def occupied(self, threshold: float = 0.0) -> np.ndarray:
        """Boolean grid: log-odds above ``threshold`` (more likely occupied than not)."""
        return self.logodds > threshold

    # -- telemetry ---------------------------------------------------------------------------

    def snapshot(self, threshold: float = 0.0) -> dict[str, object]:
        """The map as a small JSON-ready dict (docs/planner.md "The log"): origin ``x0``,
        ``y0`` (m), ``cell`` (m), ``size`` (cells), and the occupied cells (log-odds above
        ``threshold``) as ``occ`` = [[row, column, log-odds rounded to 0.1], ...]."""
        ii, jj = np.nonzero(self.logodds > threshold)
        vals = np.round(self.logodds[ii, jj], 1)
        return {
            "x0": round(self.x0, 4), "y0": round(self.y0, 4), "cell": self.config.cell_m,
            "size": self.config.size,
            # tolist: Python ints and floats (a float32 widens exactly) without a numpy
            # scalar per cell
            "occ": [[a, b, v] for a, b, v in zip(ii.tolist(), jj.tolist(), vals.tolist(),
                                                 strict=True)],
        }


def _shifted(a: np.ndarray, si: int, sj: int) -> np.ndarray:
    """``a`` moved so that cell (i + si, j + sj) becomes (i, j); what enters is 0."""
    n0, n1 = a.shape
    out = np.zeros_like(a)
    if abs(si) >= n0 or abs(sj) >= n1:
        return out
    src_i = slice(max(si, 0), n0 + min(si, 0))
    dst_i = slice(max(-si, 0), n0 + min(-si, 0))
    src_j = slice(max(sj, 0), n1 + min(sj, 0))
    dst_j = slice(max(-sj, 0), n1 + min(-sj, 0))
    out[dst_i, dst_j] = a[src_i, src_j]
    return out
