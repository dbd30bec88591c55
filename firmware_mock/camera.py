"""A simulated camera: small grey images of the world's textured walls, from the true pose.

:func:`render` ray-casts one ray per image column from the camera (mounted on the robot,
looking forward), finds the surface each ray meets and where along it (m from the segment's
start; arc length on a circle), and fills the column from a fixed camera height: a pixel row
looks at height ``height_m + (cy - v) * depth / f`` on the wall, which is textured between 0
and ``wall_height_m``; below is a flat grey floor, above a flat grey ceiling. The texture is a
seeded two-octave value noise over (along-wall m, height m) with the world file's cell size
(:attr:`firmware_mock.world.World.seg_textures`), faded to its mean where a cell spans under two
pixels (far away) so distant walls do not alias into fake flow; a blank surface is flat grey.
Everything is numpy over (rows x columns) and (columns x obstacles): 3 to 4 ms of CPU a frame
at 160 x 120 here (bench/flow.py).

:class:`SimCamera` is a peripheral of :class:`firmware_mock.MockRobot` (``robot.peripherals``):
every ``1 / rate_hz`` of firmware time it renders the true pose, adds seeded Gaussian pixel
noise (std ``noise`` grey levels), and makes the frame available ``latency_s`` later
(:meth:`SimCamera.ready`). Frame ``k`` of seed ``s`` is the same image on every run: the noise
comes from ``numpy.random.default_rng((s, k))``, the time from the simulated clock.

Units: m, rad, s; pixel values 0..255 (uint8).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

import numpy as np

from firmware_mock.world import World

FLOOR_GREY = 90
CEILING_GREY = 170
WALL_GREY = 128
"""Grey levels of the flat floor, ceiling and a blank wall."""


@dataclass(frozen=True, slots=True)
class CameraModel:
    """A pinhole camera on the robot: image ``width`` x ``height`` px, horizontal field of view
    ``hfov_rad`` (square pixels), mounted ``x_m`` forward of the robot centre at ``height_m``
    above the floor, looking along the robot's heading; walls are ``wall_height_m`` tall."""

    width: int = 160
    height: int = 120
    hfov_rad: float = math.radians(90.0)
    x_m: float = 0.2
    height_m: float = 0.4
    wall_height_m: float = 2.0
    max_range_m: float = 30.0

    @property
    def focal_px(self) -> float:
        """Focal length (px)."""
        return 0.5 * self.width / math.tan(0.5 * self.hfov_rad)

    def column_bearings(self) -> np.ndarray:
        """(width,) bearing of each column's centre (rad, + left of the optical axis)."""
        u = np.arange(self.width) + 0.5
        return np.arctan((0.5 * self.width - u) / self.focal_px)


def _hash01(i: np.ndarray, j: np.ndarray, seed: np.ndarray) -> np.ndarray:
    """A value in [0, 1) for each integer lattice point (i, j) and seed (a 64-bit mix)."""
    h = (i.astype(np.int64).view(np.uint64) * np.uint64(0x9E3779B97F4A7C15)
         ^ j.astype(np.int64).view(np.uint64) * np.uint64(0xC2B2AE3D27D4EB4F)
         ^ seed.astype(np.int64).view(np.uint64) * np.uint64(0x165667B19E3779F9))
    h ^= h >> np.uint64(33)
    h *= np.uint64(0xFF51AFD7ED558CCD)
    h ^= h >> np.uint64(33)
    h *= np.uint64(0xC4CEB9FE1A85EC53)
    h ^= h >> np.uint64(33)
    return (h >> np.uint64(11)).astype(np.float64) * (1.0 / 2**53)


_LATTICES: dict[tuple[int, int, int, int, int], np.ndarray] = {}
"""Lattice values by (seed, i0, j0, ni, nj): a wall's noise is hashed once, then gathered."""


def _lattice(seed: int, i0: int, j0: int, ni: int, nj: int) -> np.ndarray:
    key = (seed, i0, j0, ni, nj)
    lat = _LATTICES.get(key)
    if lat is None:
        if len(_LATTICES) > 256:
            _LATTICES.clear()
        ii, jj = np.meshgrid(np.arange(i0, i0 + ni), np.arange(j0, j0 + nj), indexing="ij")
        lat = _hash01(ii, jj, np.full(ii.shape, seed))
        _LATTICES[key] = lat
    return lat


def _value_noise(s: np.ndarray, z: np.ndarray, seed: int) -> np.ndarray:
    """Smooth noise in [0, 1] at (s, z) in cell units (bilinear with a smoothstep). The lattice
    is hashed over a range rounded out to 64 cells, so one wall's values are cached."""
    fi, fj = np.floor(s), np.floor(z)
    fs, fz = s - fi, z - fj
    fs = fs * fs * (3.0 - 2.0 * fs)
    fz = fz * fz * (3.0 - 2.0 * fz)
    i, j = fi.astype(np.int64), fj.astype(np.int64)
    i0, j0 = int(i.min()) // 64 * 64, int(j.min()) // 64 * 64
    ni = (int(i.max()) + 2 - i0 + 63) // 64 * 64
    nj = (int(j.max()) + 2 - j0 + 63) // 64 * 64
    lat = _lattice(seed, i0, j0, ni, nj)
    i -= i0
    j -= j0
    a, b = lat[i, j], lat[i + 1, j]
    c, d = lat[i, j + 1], lat[i + 1, j + 1]
    return (a + (b - a) * fs) * (1.0 - fz) + (c + (d - c) * fs) * fz


def texture(s: np.ndarray, z: np.ndarray, seed: int, scale_m: float) -> np.ndarray:
    """Texture value in [0, 1] of the surface with ``seed`` at along-surface ``s`` (m) and
    height ``z`` (m): two octaves of value noise, cells of ``scale_m`` and ``scale_m / 2``."""
    cs, cz = s / scale_m, z / scale_m
    return 0.65 * _value_noise(cs, cz, seed) + 0.35 * _value_noise(2.0 * cs, 2.0 * cz, seed + 7)


def _hits(world: World, ox: float, oy: float, ang: np.ndarray, max_range: float
          ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Per ray: distance (m), texture row (seed, scale, contrast) and along-surface s (m)."""
    n = len(ang)
    dx, dy = np.cos(ang), np.sin(ang)
    best = np.full(n, math.inf)
    tex = np.tile(np.array([-1.0, 1.0, 0.0]), (n, 1))
    s_at = np.zeros(n)
    seg = world.segments
    if len(seg):
        sx, sy = seg[:, 0], seg[:, 1]
        ex, ey = seg[:, 2] - sx, seg[:, 3] - sy
        with np.errstate(divide="ignore", invalid="ignore"):
            den = dx[:, None] * ey[None, :] - dy[:, None] * ex[None, :]
            qx, qy = sx[None, :] - ox, sy[None, :] - oy
            t = (qx * ey[None, :] - qy * ex[None, :]) / den
            u = (qx * dy[:, None] - qy * dx[:, None]) / den
            ok = (np.abs(den) > 1e-12) & (t >= 0.0) & (u >= 0.0) & (u <= 1.0)
            t = np.where(ok, t, math.inf)
        k = np.argmin(t, axis=1)
        tk = t[np.arange(n), k]
        hit = tk < best
        best = np.where(hit, tk, best)
        assert world.seg_textures is not None
        tex[hit] = world.seg_textures[k[hit]]
        s_at = np.where(hit, u[np.arange(n), k] * np.hypot(ex[k], ey[k]), s_at)
    cir = world.circles
    if len(cir):
        cx, cy, r = cir[:, 0], cir[:, 1], cir[:, 2]
        px, py = ox - cx, oy - cy
        b = dx[:, None] * px[None, :] + dy[:, None] * py[None, :]
        c = px * px + py * py - r * r
        disc = b * b - c[None, :]
        with np.errstate(invalid="ignore"):
            tc = -b - np.sqrt(disc)
        tc = np.where((disc >= 0.0) & (tc >= 0.0), tc, math.inf)
        k = np.argmin(tc, axis=1)
        tk = tc[np.arange(n), k]
        hit = tk < best
        best = np.where(hit, tk, best)
        assert world.circle_textures is not None
        tex[hit] = world.circle_textures[k[hit]]
        hx, hy = ox + tk * dx - cx[k], oy + tk * dy - cy[k]
        s_at = np.where(hit, np.arctan2(hy, hx) * r[k], s_at)
    best[best > max_range] = math.inf
    return best, tex, s_at, np.isfinite(best)


def render(world: World, x: float, y: float, theta: float,
           cam: CameraModel = CameraModel()) -> np.ndarray:
    """The (height, width) float image (grey levels, no noise) the camera sees from the robot
    pose (x m, y m, theta rad) in ``world``."""
    f = cam.focal_px
    bear = cam.column_bearings()
    ox, oy = x + cam.x_m * math.cos(theta), y + cam.x_m * math.sin(theta)
    dist, tex, s_at, seen = _hits(world, ox, oy, theta + bear, cam.max_range_m)
    depth = np.where(seen, dist * np.cos(bear), math.inf)  # along the optical axis (m)
    rows = (0.5 * cam.height - (np.arange(cam.height) + 0.5)) / f  # tan of each row's elevation
    with np.errstate(invalid="ignore"):
        z = cam.height_m + rows[:, None] * depth[None, :]  # height on the wall per pixel (m)
    img = np.where(rows[:, None] > 0.0, float(CEILING_GREY), float(FLOOR_GREY)).repeat(
        cam.width, axis=1)
    on_wall = seen[None, :] & (z >= 0.0) & (z <= cam.wall_height_m)
    textured = tex[:, 0] >= 0.0
    zc = np.clip(np.nan_to_num(z, posinf=0.0, neginf=0.0), 0.0, cam.wall_height_m)
    for row in np.unique(tex[seen & textured], axis=0):
        cols = np.flatnonzero(seen & (tex == row).all(axis=1))
        seed, scale, contrast = int(row[0]), float(row[1]), float(row[2])
        zz = zc[:, cols]
        ss = np.broadcast_to(s_at[cols], zz.shape)
        # pixels per texture cell: under ~2 the pattern aliases, so fade to the mean grey
        ppc = scale * f / np.maximum(dist[cols], 1e-6)
        fade = np.clip(ppc / 2.0 - 0.5, 0.0, 1.0) * contrast
        wall = WALL_GREY + 200.0 * (texture(ss, zz, seed, scale) - 0.5) * fade[None, :]
        img[:, cols] = np.where(on_wall[:, cols], wall, img[:, cols])
    blank = np.flatnonzero(seen & ~textured)
    if len(blank):
        img[:, blank] = np.where(on_wall[:, blank], float(WALL_GREY), img[:, blank])
    return img


@dataclass
class SimFrame:
    """One frame: sequence number, capture time and delivery time (s, the firmware clock),
    the true pose at capture (m, m, rad) and the image (uint8, height x width)."""

    seq: int
    t: float
    ready_t: float
    pose: tuple[float, float, float]
    image: np.ndarray


@dataclass
class SimCamera:
    """A camera on the mock robot (see the module doc). ``drop_rate``: the share of frames
    lost (seeded); ``max_queue``: frames held for the reader at most (older ones are lost,
    as a driver's ring buffer loses them)."""

    world: World
    model: CameraModel = field(default_factory=CameraModel)
    rate_hz: float = 10.0
    latency_s: float = 0.05
    noise: float = 2.0
    seed: int = 0
    drop_rate: float = 0.0
    max_queue: int = 8
    frames: int = 0
    dropped: int = 0

    def __post_init__(self) -> None:
        self._next: float | None = None
        self._queue: deque[SimFrame] = deque()

    def tick(self, t: float, x: float, y: float, theta: float) -> None:
        """Called every firmware tick with the time (s) and the true pose (m, m, rad)."""
        if self._next is None:
            self._next = t
        if t + 1e-9 < self._next:
            return
        self._next += 1.0 / self.rate_hz
        if self._next <= t:
            self._next = t + 1.0 / self.rate_hz
        k = self.frames
        self.frames += 1
        rng = np.random.default_rng((self.seed, k))
        if self.drop_rate > 0.0 and rng.random() < self.drop_rate:
            self.dropped += 1
            return
        img = render(self.world, x, y, theta, self.model)
        if self.noise > 0.0:
            img = img + rng.normal(0.0, self.noise, img.shape)
        frame = SimFrame(k, t, t + self.latency_s, (x, y, theta),
                         np.clip(np.rint(img), 0, 255).astype(np.uint8))
        self._queue.append(frame)
        while len(self._queue) > self.max_queue:
            self._queue.popleft()
            self.dropped += 1

    def ready(self, now: float) -> list[SimFrame]:
        """The frames delivered by ``now`` (s) and not read yet, oldest first."""
        out = []
        while self._queue and self._queue[0].ready_t <= now + 1e-9:
            out.append(self._queue.popleft())
        return out
