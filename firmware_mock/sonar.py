"""The sonar ring: 16 transducers, a beam cone cast as rays, firing order and timing.

* Poses: the model's sonar table (ARIA p2dx.p, docs/protocol.md §5), robot frame.
* Beam: a 30 deg cone (the Polaroid 6500 ranging module's main lobe is about 30 deg wide at
  -6 dB; ARIA's ArSonarDevice and MobileSim's sonar model use a cone of about this width),
  cast as ``rays`` rays spread evenly over the cone; the reading is the nearest echo over
  the rays, like a real transducer whose first return wins.
* Range: 0.1 .. 5 m. Nothing within 5 m gives the max-range reading (5000 mm); anything
  nearer than 0.1 m reads 0.1 m (the ringdown blanks closer echoes).
* Timing (p2os profile): one transducer of each bank (0-7 and 8-15) fires every 40 ms, both
  banks at once, in order 0..7 / 8..15, so the whole ring takes 320 ms and each 100 ms SIP
  carries the 4-6 readings fired since the previous one (POLLING changes the order: see
  docs/mock.md). The mobilesim profile fires all 16 every SIP cycle, as AMRISim does (see
  the captures).
* Edges and thin things: a transducer hears the whole cone, not a handful of rays. A wall end,
  a corner or a thin post inside the cone (a segment end point, a circle's nearest point) that
  no ray happens to hit still returns an echo at its distance, unless something nearer hides
  it (checked with one ray towards it). Without this, a zero-thickness wall seen edge-on falls
  between the rays and is never heard, which no real transducer does to a wall end.
* Casting: every ray of every firing in a SIP cycle in one batch (:meth:`SonarRing.ranges`,
  :meth:`firmware_mock.world.World.cast_rows`).
* Noise: optional seeded Gaussian range noise (std in m) and a dropout probability (a
  missed, specular echo reads max range). Off by default.
* Compiled: with :attr:`SonarRing.compiled` set (the simulator sets it when the compiled
  kernels are switched on) the casting and the edge echoes run as one numba kernel
  (:mod:`firmware_mock.sonar_compiled`: the same ranges to ~1e-12 m; the noise is drawn here,
  from the same generator, in the same order).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from firmware_mock.world import World
from p2dx.params import SonarPose

BEAM_WIDTH_RAD = math.radians(30.0)
BEAM_RAYS = 5
SONAR_PERIOD_S = 0.040
"""Time between firings of one bank (s)."""
MAX_RANGE_M = 5.0
MIN_RANGE_M = 0.1
EDGE_CANDIDATES = 4
"""Edge echoes checked per firing, nearest first (see :meth:`SonarRing._edge_echoes`)."""


_KERNEL: list = []


def _compiled_kernel():  # numba's dispatcher
    """:func:`firmware_mock.sonar_compiled.cast_firings`, imported on first use (numba's
    import costs about a second; a ring that never casts compiled never pays it)."""
    if not _KERNEL:
        from firmware_mock.sonar_compiled import cast_firings

        _KERNEL.append(cast_firings)
    return _KERNEL[0]


class SonarRing:
    """Geometry and noise of the ring; :meth:`measure` casts a batch of firings."""

    def __init__(
        self,
        poses: Sequence[SonarPose],
        beam_width_rad: float = BEAM_WIDTH_RAD,
        rays: int = BEAM_RAYS,
        max_range_m: float = MAX_RANGE_M,
        min_range_m: float = MIN_RANGE_M,
        noise_sigma_m: float = 0.0,
        dropout: float = 0.0,
        seed: int | None = None,
        compiled: bool = False,
    ) -> None:
        self.compiled = compiled
        """Cast by :func:`firmware_mock.sonar_compiled.cast_firings` (numba must be installed)."""
        self.poses = tuple(poses)
        self.count = len(self.poses)
        self.max_range_m = max_range_m
        self.min_range_m = min_range_m
        self.noise_sigma_m = noise_sigma_m
        self.dropout = dropout
        self.rng = np.random.default_rng(seed)
        self.beam_width_rad = beam_width_rad
        if rays <= 1:
            self._offsets = np.zeros(1)
        else:
            self._offsets = np.linspace(-beam_width_rad / 2, beam_width_rad / 2, rays)
        self._px = np.array([p.x_m for p in self.poses])
        self._py = np.array([p.y_m for p in self.poses])
        self._ph = np.array([p.heading_rad for p in self.poses])
        # Each ray in the robot frame as a row for World.cast_rows (see _rows_at):
        # u, v (unit direction), a, b (origin, m), a v - b u, a u + b v, a^2 + b^2, 1.
        ang = self._ph[:, None] + self._offsets[None, :]
        u, v = np.cos(ang), np.sin(ang)
        a = np.broadcast_to(self._px[:, None], u.shape)
        b = np.broadcast_to(self._py[:, None], u.shape)
        self._base = np.stack(
            (u, v, a, b, a * v - b * u, a * u + b * v, a * a + b * b, np.ones_like(u))
        )  # (8, count, rays)
        self._ray_cache: dict[tuple[int, ...], np.ndarray] = {}
        self.reach_m = float(np.hypot(self._px, self._py).max()) if self.count else 0.0
        """Farthest transducer from the robot centre (m)."""

    def banks(self) -> tuple[tuple[int, ...], ...]:
        """The firing banks: (0..7, 8..15) for 16 transducers, one bank otherwise."""
        if self.count == 16:
            return (tuple(range(8)), tuple(range(8, 16)))
        return (tuple(range(self.count)),)

    @staticmethod
    def _pose_matrix(x: float, y: float, th: float) -> np.ndarray:
        """(8, 8) G^T: G^T @ robot-frame ray columns = world-frame ray columns at (x, y, th).

        Each world-frame quantity is linear in the robot-frame ones: with c, s = cos, sin th,
        d = R d_r, o = R o_r + X, o x d = o_r x d_r + X x d, o.d = o_r.d_r + X.d,
        |o|^2 = |o_r|^2 + 2 X.(R o_r) + |X|^2.
        """
        c, s = math.cos(th), math.sin(th)
        xc_ys, ys_xc = x * c + y * s, y * c - x * s
        g = np.zeros((8, 8))
        g[0, 0], g[1, 0], g[0, 1], g[1, 1] = c, -s, s, c  # direction
        g[2, 2], g[3, 2], g[7, 2] = c, -s, x  # origin x
        g[2, 3], g[3, 3], g[7, 3] = s, c, y  # origin y
        g[4, 4], g[0, 4], g[1, 4] = 1.0, -ys_xc, xc_ys  # o x d = o_r x d_r + X x d
        g[5, 5], g[0, 5], g[1, 5] = 1.0, xc_ys, ys_xc  # o . d = o_r . d_r + X . d
        g[6, 6], g[2, 6], g[3, 6] = 1.0, 2.0 * xc_ys, 2.0 * ys_xc  # |o|^2
        g[7, 6], g[7, 7] = x * x + y * y, 1.0
        return g.T

    def measure(
        self,
        world: World | None,
        firings: Sequence[tuple[int, float, float, float]],
    ) -> list[float]:
        """Ranges (m) for ``firings`` = [(sonar number, robot x, y, theta)] in world frame.

        Every result is within [min_range, max_range]; max_range means "no echo". All rays of
        all firings are cast in one batch (firings at one pose share one transform).
        """
        groups: list[tuple[list[int], float, float, float]] = []
        for num, x, y, th in firings:
            if groups and groups[-1][1:] == (x, y, th):
                groups[-1][0].append(num)
            else:
                groups.append(([num], x, y, th))
        return self.ranges(world, [(tuple(g[0]), *g[1:]) for g in groups]).tolist()

    def ranges(
        self, world: World | None, groups: Sequence[tuple[tuple[int, ...], float, float, float]]
    ) -> np.ndarray:
        """:meth:`measure` for firings grouped by pose: [(sonar numbers, x, y, theta)].

        Returns the ranges (m) as an array, in the order of the numbers within the groups.
        """
        n = sum(len(g[0]) for g in groups)
        if n == 0:
            return np.zeros(0)
        d = self._echoes(world, groups, n)
        if self.noise_sigma_m > 0:
            d = d + self.rng.normal(0.0, self.noise_sigma_m, n)
        if self.dropout > 0:
            d = np.where(self.rng.random(n) < self.dropout, math.inf, d)
        d = np.where(d > self.max_range_m, self.max_range_m, d)
        return np.maximum(d, self.min_range_m)

    def raw_ranges(
        self, world: World | None, groups: Sequence[tuple[tuple[int, ...], float, float, float]],
        range_conv_factor: float,
    ) -> list[int]:
        """:meth:`ranges` as the SIP carries them: ``round(m * 1000 / range_conv_factor)``
        (half to even), at most 0xFFFF.

        The SIP cycle's path: the same echoes, the same draws from the generator in the same
        order, and the same IEEE operations on each value as :meth:`ranges` followed by
        numpy's ``rint``, in Python floats (a SIP carries a handful of readings: a dozen numpy
        calls on arrays that small cost more than the arithmetic).
        ``tests/firmware_mock/test_sonar_raw.py`` holds both to the same integers.
        """
        n = sum(len(g[0]) for g in groups)
        if n == 0:
            return []
        d = self._echoes(world, groups, n).tolist()
        sigma = self.noise_sigma_m
        if sigma > 0:
            # rng.normal(0.0, sigma, n) is 0.0 + sigma * z for the same standard normal draws z
            # (numpy's random_normal), so the same values from the same generator state
            d = [a + sigma * z for a, z in zip(d, self.rng.standard_normal(n).tolist(),
                                               strict=True)]
        if self.dropout > 0:
            drop = (self.rng.random(n) < self.dropout).tolist()
            d = [math.inf if k else a for a, k in zip(d, drop, strict=True)]
        hi, lo = self.max_range_m, self.min_range_m
        out = []
        for a in d:
            if a > hi:
                a = hi
            if a < lo:
                a = lo
            r = round(a * 1000.0 / range_conv_factor)
            out.append(r if r < 0xFFFF else 0xFFFF)
        return out

    def _echoes(
        self, world: World | None, groups: Sequence[tuple[tuple[int, ...], float, float, float]],
        n: int,
    ) -> np.ndarray:
        """The nearest echo (m, inf if none) of each of the ``n`` firings, before noise."""
        if world is None or (len(world.segments) == 0 and len(world.circles) == 0):
            return np.full(n, math.inf)
        if self.compiled:
            return self._cast_compiled(world, groups, n)
        parts = [self._pose_matrix(x, y, th) @ self._rays(idx) for idx, x, y, th in groups]
        rows = parts[0] if len(parts) == 1 else np.concatenate(parts, axis=1)
        x0, y0 = groups[0][1], groups[0][2]
        cell = world.cell(x0, y0)
        near = None
        if all(world.cell(g[1], g[2]) == cell for g in groups[1:]):
            near = world.near(x0, y0, self.max_range_m + self.reach_m)
        ks, kc = near if near is not None else (world._k_seg, world._k_circ)
        hits = world.cast_rows(rows, ks, kc, self.max_range_m)
        d = hits.reshape(n, self._offsets.size).min(axis=1)
        return self._edge_echoes(world, groups, d, ks, kc, near)

    def _cast_compiled(
        self, world: World, groups: Sequence[tuple[tuple[int, ...], float, float, float]], n: int
    ) -> np.ndarray:
        """The nearest echo of each firing (m, inf if none) by the compiled kernel, against
        the same obstacles and edge points as the numpy path."""
        kernel = _compiled_kernel()
        flat: list[float] = []
        sonar: list[int] = []
        x0, y0 = groups[0][1], groups[0][2]
        cell = world.cell(x0, y0)
        one_cell = True
        for idx, x, y, th in groups:
            if one_cell and (x != x0 or y != y0) and world.cell(x, y) != cell:
                one_cell = False
            for i in idx:
                flat += (x, y, th)
                sonar.append(i)
        if one_cell:
            ks, kc, pts = world.near_view(x0, y0, self.max_range_m + self.reach_m)
        else:
            ks, kc, pts = world._k_seg, world._k_circ, world.edge_points
        return kernel(np.array(flat).reshape(n, 3), np.array(sonar, dtype=np.int64), self._px,
                      self._py, self._ph, self._offsets, ks, kc, pts, self.max_range_m,
                      self.beam_width_rad / 2, EDGE_CANDIDATES)

    def _edge_echoes(
        self, world: World, groups: Sequence[tuple[tuple[int, ...], float, float, float]],
        d: np.ndarray, k_seg: np.ndarray, k_circ: np.ndarray,
        near: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> np.ndarray:
        """``d`` (m, one per firing) lowered to the nearest visible segment end point or circle
        inside each firing's cone (see the module docstring); of a firing's candidates only
        the :data:`EDGE_CANDIDATES` nearest are checked (a map's point cloud puts hundreds in
        one cone). ``k_seg``, ``k_circ``: the packed obstacles the firings' rays were cast
        against (every one within the maximum range of the transducers): a candidate is nearer
        than ``d``, so its visibility ray needs no other. ``near``: set when those are the
        obstacles of :meth:`World.near` for the firings' cell (then so are the candidates)."""
        if near is not None:
            pts = world.near_edges(groups[0][1], groups[0][2], self.max_range_m + self.reach_m)
        else:
            pts = world.edge_points
        if len(pts) == 0:
            return d
        ox, oy, head = [], [], []
        for idx, x, y, th in groups:
            c, s_ = math.cos(th), math.sin(th)
            for i in idx:
                ox.append(x + c * self._px[i] - s_ * self._py[i])
                oy.append(y + s_ * self._px[i] + c * self._py[i])
                head.append(th + self._ph[i])
        ox_a, oy_a, head_a = np.array(ox), np.array(oy), np.array(head)
        dx = pts[None, :, 0] - ox_a[:, None]
        dy = pts[None, :, 1] - oy_a[:, None]
        r = np.hypot(dx, dy) - pts[None, :, 2]  # circles: to the rim
        bearing = np.arctan2(dy, dx) - head_a[:, None]
        bearing = (bearing + math.pi) % (2.0 * math.pi) - math.pi
        cand = (np.abs(bearing) <= self.beam_width_rad / 2) & (r < d[:, None]) & (r > 0.0)
        if not cand.any():
            return d
        if cand.sum(axis=1).max() > EDGE_CANDIDATES:
            rank = np.argsort(np.where(cand, r, np.inf), axis=1)[:, :EDGE_CANDIDATES]
            keep = np.zeros_like(cand)
            np.put_along_axis(keep, rank, True, axis=1)
            cand &= keep
        f, e = np.nonzero(cand)
        ang = np.arctan2(dy[f, e], dx[f, e])
        # one ray towards each candidate: a nearer obstacle in between hides it (a ray grazing
        # the candidate's own segment stops at the point itself, hence the tolerance)
        ox_f, oy_f = ox_a[f], oy_a[f]
        ux, uy = np.cos(ang), np.sin(ang)
        rows = np.stack((ux, uy, ox_f, oy_f, ox_f * uy - oy_f * ux, ox_f * ux + oy_f * uy,
                         ox_f * ox_f + oy_f * oy_f, np.ones_like(ox_f)))
        seen = world.cast_rows(rows, k_seg, k_circ, self.max_range_m) >= r[f, e] - 1e-3
        if not seen.any():
            return d
        out = d.copy()
        np.minimum.at(out, f[seen], r[f, e][seen])
        return out

    def _rays(self, idx: tuple[int, ...]) -> np.ndarray:
        """Robot-frame ray columns (8, len(idx) * rays) of these transducers (cached)."""
        got = self._ray_cache.get(idx)
        if got is None:
            got = self._ray_cache[idx] = np.ascontiguousarray(
                self._base[:, list(idx)].reshape(8, -1)
            )
        return got
