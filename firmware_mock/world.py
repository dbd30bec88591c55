"""Worlds for the mock robot: walls, boxes and circles in metres, loaded from YAML.

File format (docs/design.md, "Files a user writes")::

    world: paper-lab                                   # name (optional, text)
    walls:   [[[-1, -1.5], [16, -1.5]], ...]           # segments [[x1, y1], [x2, y2]] (m)
    boxes:   [{center: [6, 0.3], size: [0.6, 0.6], heading_deg: 0}]   # size = [length, width]
    circles: [{center: [11, 3], radius: 0.3}]
    # a box or circle with `low: true` lies below the sonar plane (a kerb, a table's foot):
    # the body collides with it, the sonars never see it, the CAN range sensors do
    start:   {x: 0, y: 0, heading_deg: 0}              # optional true start pose
    goal:    {x: 15, y: 5}                             # optional, informative only
    map:     office.map                                # optional ARIA map (docs/maps.md)
    texture: {seed: 3, scale_m: 0.1, contrast: 1.0}    # optional: what the simulated camera
    # sees on every wall, box and circle (firmware_mock/camera.py); a wall may be written
    # {from: [x1, y1], to: [x2, y2], texture: {...}} and a box or circle may carry its own
    # texture (null: blank)

``map:`` is relative to the world file; the map's lines, points and boxes join the obstacles,
and the start defaults to the map's home.
A ``.map`` file itself is a world too (:func:`load_world`, :mod:`firmware_mock.aria_map`).

Geometry: every box becomes its four edge segments; ray casting and clearance queries work
on one segment array and one circle array (numpy, vectorised over rays x obstacles).
Low obstacles are in those arrays too (collisions, metrics and plots see every obstacle);
``low_segments`` / ``low_circles`` mark them, and :meth:`World.raycast` (the sonars) skips them
unless asked with ``low=True`` (the CAN board's sensors, mounted low: docs/can.md).
About 600 lines: the format's checks (walls, boxes, circles, textures) stay beside the type
they build, one module for the world file.
"""

from __future__ import annotations

import difflib
import math
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from p2dx.yamlsource import YamlDoc, YamlSourceError, load_yaml, load_yaml_text, shown_name

BUILTIN_WORLDS = ("empty", "paper", "corridor", "obstacles")

_TOP_KEYS = {"world", "walls", "boxes", "circles", "start", "goal", "map", "odometry_error",
             "texture"}
_TEXTURE_KEYS = {"seed", "scale_m", "contrast"}
BLANK = (-1.0, 0.0, 0.0)
"""A blank (untextured) surface in :attr:`World.seg_textures` / :attr:`World.circle_textures`."""


@dataclass(frozen=True)
class Pose:
    """A planar pose: x, y in m, theta in rad (CCW from the world x axis)."""

    x: float = 0.0
    y: float = 0.0
    theta: float = 0.0


@dataclass
class World:
    """Static obstacles in the world frame (m).

    ``segments`` is an (N, 4) array of x1, y1, x2, y2 (walls plus box edges); ``circles`` an
    (M, 3) array of cx, cy, r. ``low_segments`` (N,) and ``low_circles`` (M,) are True for
    the obstacles below the sonar plane (default: none).
    """

    name: str = "empty"
    segments: np.ndarray = field(default_factory=lambda: np.zeros((0, 4)))
    circles: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    start: Pose = field(default_factory=Pose)
    goal: tuple[float, float] | None = None
    source: str = "<built-in>"
    low_segments: np.ndarray | None = None
    low_circles: np.ndarray | None = None
    aria_map: Any = None
    """The :class:`~firmware_mock.aria_map.AriaMap` the world was built from, or None."""
    odometry_error: dict[str, float] | None = None
    """The world file's ``odometry_error:`` (keys: physics.ODOMETRY_ERROR_KEYS), or None: the
    mock's odometry then drifts as that says unless the caller gives its own noise model."""
    seg_textures: np.ndarray | None = None
    """(N, 3) per segment: texture seed, cell size (m), contrast (0..1); seed -1 = blank.
    None: every surface blank (what the simulated camera sees, firmware_mock/camera.py)."""
    circle_textures: np.ndarray | None = None
    """(M, 3) per circle, as :attr:`seg_textures`."""

    def __post_init__(self) -> None:
        self.segments = np.asarray(self.segments, dtype=float).reshape(-1, 4)
        self.circles = np.asarray(self.circles, dtype=float).reshape(-1, 3)
        self.low_segments = _mask(self.low_segments, len(self.segments))
        self.low_circles = _mask(self.low_circles, len(self.circles))
        self.seg_textures = _textures(self.seg_textures, len(self.segments))
        self.circle_textures = _textures(self.circle_textures, len(self.circles))
        # the sonars' view: what stands above the sonar plane
        tall_s = self.segments[~self.low_segments]
        tall_c = self.circles[~self.low_circles]
        self._tall = (tall_s, tall_c)
        self._k_low = (_pack(self.segments, self.circles)
                       if self.low_segments.any() or self.low_circles.any() else None)
        s = self.segments
        self._sx, self._sy = s[:, 0], s[:, 1]
        self._ex, self._ey = s[:, 2] - s[:, 0], s[:, 3] - s[:, 1]
        self._elen2 = np.maximum(self._ex * self._ex + self._ey * self._ey, 1e-18)
        self._seg_list = [tuple(map(float, r)) for r in s]
        self._circ_list = [tuple(map(float, r)) for r in self.circles]
        self._k_seg, self._k_circ = _pack(tall_s, tall_c)
        ends = np.concatenate((tall_s[:, 0:2], tall_s[:, 2:4])) if len(tall_s) else np.zeros((0, 2))
        self.edge_points = np.concatenate((
            np.column_stack((ends, np.zeros(len(ends)))), tall_c
        )) if len(ends) or len(tall_c) else np.zeros((0, 3))
        """(K, 3) x, y, radius (m): segment end points (radius 0) and circles, the places a
        sonar cone hears even between its rays (:mod:`firmware_mock.sonar`)."""
        self._near: dict[tuple[int, int, float], tuple[np.ndarray, np.ndarray]] = {}
        self._memo: dict[tuple[float, float], tuple[float, float, float]] = {}

    # ------------------------------------------------------------------ ray casting
    def raycast(
        self,
        ox: np.ndarray | float,
        oy: np.ndarray | float,
        angle: np.ndarray | float,
        max_range: float = math.inf,
        low: bool = False,
        near: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> np.ndarray:
        """Distance (m) along each ray to the first obstacle, ``inf`` if none within range.

        ``ox``, ``oy`` (m) and ``angle`` (rad, world frame) broadcast to one shape (the rays).
        A ray starting inside a circle or exactly on a segment reports 0. ``low``: the rays
        run below the sonar plane and see the low obstacles too. ``near``: the
        packed (tall) obstacles of :meth:`near` to cast against instead of all of them
        (rays that stay inside that radius get the same answer, much faster on a big
        map); it takes precedence over ``low``.
        """
        ox, oy, angle = np.broadcast_arrays(
            np.asarray(ox, dtype=float), np.asarray(oy, dtype=float), np.asarray(angle, float)
        )
        shape = ox.shape
        ox, oy, angle = ox.reshape(-1), oy.reshape(-1), angle.reshape(-1)
        dx, dy = np.cos(angle), np.sin(angle)
        rows = np.stack(
            (dx, dy, ox, oy, ox * dy - oy * dx, ox * dx + oy * dy, ox * ox + oy * oy,
             np.ones_like(ox))
        )
        if near is not None:
            ks, kc = near
        elif low and self._k_low is not None:
            ks, kc = self._k_low
        else:
            ks, kc = self._k_seg, self._k_circ
        return self.cast_rows(rows, ks, kc, max_range).reshape(shape)

    def cast_rows(
        self, rows: np.ndarray, k_seg: np.ndarray, k_circ: np.ndarray, max_range: float
    ) -> np.ndarray:
        """Ray casting core: distance (m) along each ray, ``inf`` beyond ``max_range`` (m).

        ``rows`` is (8, R), one column per ray: ``dx, dy, ox, oy, ox*dy - oy*dx,
        ox*dx + oy*dy, ox^2 + oy^2, 1`` (unit direction, origin in m). ``k_seg`` (3N, 8) and
        ``k_circ`` (2M, 8) are the packed obstacles (all: ``_k_seg`` / ``_k_circ``; or
        :meth:`near`). One matrix product per obstacle kind gives every obstacle x ray
        quantity at once; the rest is a handful of array operations on contiguous blocks.
        """
        best = None
        with np.errstate(divide="ignore", invalid="ignore"):
            ns = k_seg.shape[0] // 3
            if ns:
                # ray o + t d, segment s + u e: den = d x e, t = (s - o) x e / den,
                # u = (s - o) x d / den; a hit if |den| > 1e-12, t >= 0 and 0 <= u <= 1.
                p = k_seg @ rows
                den = p[:ns]
                tu = p[ns:].reshape(2, ns, -1) / den
                t, u = tu[0], tu[1]
                m = np.minimum(t, u)
                np.minimum(m, 1.0 - u, out=m)
                ok = m >= 0.0
                ok &= np.abs(den) > 1e-12
                best = np.minimum.reduce(t, axis=0, where=ok, initial=math.inf)
            nc = k_circ.shape[0] // 2
            if nc:
                # |o + t d - c| = r: t^2 + 2 b t + c = 0 with b = (o - c).d, c = |o - c|^2 - r^2;
                # inside (c <= 0) reads 0, else the near root -b - sqrt(b^2 - c) if >= 0
                # (b^2 < c: no real root, NaN, no hit).
                p = k_circ @ rows
                b, c = p[:nc], p[nc:]
                t1 = b * b
                t1 -= c
                np.sqrt(t1, out=t1)
                t1 += b
                np.negative(t1, out=t1)
                t1[c <= 0.0] = 0.0
                tc = np.minimum.reduce(t1, axis=0, where=t1 >= 0.0, initial=math.inf)
                best = tc if best is None else np.minimum(best, tc, out=best)
        if best is None:
            return np.full(rows.shape[1], math.inf)
        if max_range != math.inf:
            best[best > max_range] = math.inf
        return best

    @staticmethod
    def cell(x: float, y: float) -> tuple[int, int]:
        """The :data:`NEAR_CELL_M` grid cell holding (x, y) (m)."""
        return math.floor(x / NEAR_CELL_M), math.floor(y / NEAR_CELL_M)

    def near(self, x: float, y: float, radius: float) -> tuple[np.ndarray, np.ndarray]:
        """Packed obstacles (``k_seg``, ``k_circ`` for :meth:`cast_rows`) that can lie
        within ``radius`` (m) of some point of the grid cell (:meth:`cell`) holding (x, y).

        Exact culling: an obstacle left out is farther than ``radius`` from every point of
        the cell, so no ray starting there can reach it within ``radius``. Cached per cell.
        Low obstacles are left out: this is the sonars' view.
        """
        i, j = self.cell(x, y)
        key = (i, j, radius)
        got = self._near.get(key)
        if got is not None:
            return got
        cx, cy = (i + 0.5) * NEAR_CELL_M, (j + 0.5) * NEAR_CELL_M
        reach = radius + NEAR_CELL_M * math.sqrt(0.5) + 1e-6
        tall_s, tall_c = self._tall
        segs = [k for k, sg in enumerate(tall_s.tolist()) if _seg_dist(cx, cy, *sg)[0] <= reach]
        # numpy for the circles: a map's point cloud is thousands of discs
        circs = np.hypot(tall_c[:, 0] - cx, tall_c[:, 1] - cy) - tall_c[:, 2] <= reach
        got = _pack(tall_s[segs], tall_c[circs])
        if len(self._near) >= 4096:
            self._near.clear()
        self._near[key] = got
        return got

    def near_edges(self, x: float, y: float, radius: float) -> np.ndarray:
        """The rows of :attr:`edge_points` that can lie within ``radius`` (m) of some point
        of the grid cell holding (x, y) (exact culling, as :meth:`near`; cached per cell)."""
        i, j = self.cell(x, y)
        key = (i, j, radius, "edges")
        got = self._near.get(key)  # type: ignore[call-overload]
        if got is not None:
            return got
        cx, cy = (i + 0.5) * NEAR_CELL_M, (j + 0.5) * NEAR_CELL_M
        reach = radius + NEAR_CELL_M * math.sqrt(0.5) + 1e-6
        e = self.edge_points
        got = e[np.hypot(e[:, 0] - cx, e[:, 1] - cy) - e[:, 2] <= reach]
        if len(self._near) >= 4096:
            self._near.clear()
        self._near[key] = got  # type: ignore[index]
        return got

    def near_view(self, x: float, y: float, radius: float) -> tuple[np.ndarray, ...]:
        """(``k_seg``, ``k_circ``) of :meth:`near` and the rows of :meth:`near_edges`, in one
        look-up (the compiled sonar asks for all three every SIP cycle). Cached per cell."""
        i, j = self.cell(x, y)
        key = (i, j, radius, "view")
        got = self._near.get(key)  # type: ignore[call-overload]
        if got is None:
            ks, kc = self.near(x, y, radius)
            got = (ks, kc, self.near_edges(x, y, radius))
            if len(self._near) >= 4096:
                self._near.clear()
            self._near[key] = got  # type: ignore[index]
        return got

    # ------------------------------------------------------------------ clearance
    def clearance(self, x: float, y: float) -> tuple[float, float, float]:
        """Distance (m) from the point to the nearest obstacle surface, and that surface point.

        Returns (distance, px, py); (inf, nan, nan) in an empty world. Plain Python (cheaper
        than numpy for a few dozen obstacles); the last few answers are memoised, since a
        robot pressed against a wall asks about the same two points every physics step.
        """
        key = (x, y)
        got = self._memo.get(key)
        if got is not None:
            return got
        best = math.inf
        bx = by = math.nan
        for x1, y1, x2, y2 in self._seg_list:
            d, px, py = _seg_dist(x, y, x1, y1, x2, y2)
            if d < best:
                best, bx, by = d, px, py
        for cx, cy, r in self._circ_list:
            dc = math.hypot(x - cx, y - cy)
            d = max(dc - r, 0.0)
            if d < best:
                if dc > 0:
                    bx, by = cx + (x - cx) * r / dc, cy + (y - cy) * r / dc
                else:
                    bx, by = cx + r, cy
                best = d
        got = (best, bx, by)
        if len(self._memo) >= 8:
            self._memo.clear()
        self._memo[key] = got
        return got

    def collides(self, x: float, y: float, radius: float) -> bool:
        """True if a disc of ``radius`` (m) at (x, y) touches an obstacle."""
        return self.clearance(x, y)[0] < radius


NEAR_CELL_M = 1.0
"""Grid cell (m) of :meth:`World.near`'s culling cache."""


def _mask(m: np.ndarray | None, n: int) -> np.ndarray:
    """A boolean (n,) mask; None = all False."""
    return np.zeros(n, dtype=bool) if m is None else np.asarray(m, dtype=bool).reshape(n)


def _textures(t: np.ndarray | None, n: int) -> np.ndarray:
    """An (n, 3) texture table; None = all blank."""
    if t is None:
        return np.tile(np.array(BLANK), (n, 1))
    return np.asarray(t, dtype=float).reshape(n, 3)


def _seg_dist(
    x: float, y: float, x1: float, y1: float, x2: float, y2: float
) -> tuple[float, float, float]:
    """Distance (m) from (x, y) to the segment, and the nearest point on it."""
    ex, ey = x2 - x1, y2 - y1
    l2 = ex * ex + ey * ey
    u = 0.0 if l2 <= 0 else ((x - x1) * ex + (y - y1) * ey) / l2
    u = 0.0 if u < 0.0 else 1.0 if u > 1.0 else u
    px, py = x1 + u * ex, y1 + u * ey
    return math.hypot(x - px, y - py), px, py


def _pack(segments: np.ndarray, circles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Obstacles as matrices for :meth:`World.cast_rows`: K (., 8) @ rays (8, R).

    Segments (N, 4) -> (3N, 8), rows [den | t numerator | u numerator] (see cast_rows);
    circles (M, 3) -> (2M, 8), rows [b | c].
    """
    sx, sy = segments[:, 0], segments[:, 1]
    ex, ey = segments[:, 2] - sx, segments[:, 3] - sy
    n = len(segments)
    ks = np.zeros((8, 3, n))
    ks[0, 0], ks[1, 0] = ey, -ex  # den = dx ey - dy ex
    ks[2, 1], ks[3, 1], ks[7, 1] = -ey, ex, sx * ey - sy * ex  # (s - o) x e
    ks[0, 2], ks[1, 2], ks[4, 2] = -sy, sx, -1.0  # (s - o) x d = s x d - o x d
    cx, cy, r = circles[:, 0], circles[:, 1], circles[:, 2]
    m = len(circles)
    kc = np.zeros((8, 2, m))
    kc[0, 0], kc[1, 0], kc[5, 0] = -cx, -cy, 1.0  # b = o.d - c.d
    kc[2, 1], kc[3, 1], kc[6, 1] = -2.0 * cx, -2.0 * cy, 1.0  # c = |o|^2 - 2 o.c + |c|^2 - r^2
    kc[7, 1] = cx * cx + cy * cy - r * r
    return (np.ascontiguousarray(ks.reshape(8, 3 * n).T),
            np.ascontiguousarray(kc.reshape(8, 2 * m).T))


# ---------------------------------------------------------------------- loading
# A mission may name any file as its world (a typo, or /etc/shadow): messages about a world
# file state the shape of a wrong value, never its text, so no line of another file is echoed.
def _shape(v: Any) -> str:
    """``v`` described without its content: its kind, and a length for text and lists."""
    if isinstance(v, bool):
        return "a boolean"
    if isinstance(v, (int, float)):
        return "a number"
    if isinstance(v, str):
        return f"text ({len(v)} characters)"
    if isinstance(v, list):
        return f"a list of {len(v)}"
    return {dict: "a mapping", type(None): "null"}.get(type(v), type(v).__name__)


def _num(doc: YamlDoc, path: tuple, v: Any, what: str) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise doc.error(path, f"{what} must be a number (m), got {_shape(v)}")
    if not math.isfinite(v):
        raise doc.error(path, f"{what} must be finite, got {v!r}")
    return float(v)


def _point(doc: YamlDoc, path: tuple, v: Any, what: str) -> tuple[float, float]:
    if not isinstance(v, list) or len(v) != 2:
        raise doc.error(path, f"{what} must be a point [x, y] in metres, got {_shape(v)}")
    return _num(doc, (*path, 0), v[0], f"{what} x"), _num(doc, (*path, 1), v[1], f"{what} y")


def _mapping(doc: YamlDoc, path: tuple, v: Any, what: str, keys: set[str], required: set[str]):
    if not isinstance(v, dict):
        raise doc.error(path, f"{what} must be a mapping, got {_shape(v)}")
    if not path and v and not any(k in keys for k in v):
        raise doc.error(path, f"not a world file: none of its keys is a world key "
                        f"({', '.join(sorted(keys))})")
    for k in v:
        if k not in keys:  # named only if it is a typo of a world key (else it is content)
            typo = difflib.get_close_matches(str(k), sorted(keys), n=1, cutoff=0.6)
            named = f" {shown_name(str(k), 40)!r}" if typo else ""
            raise doc.error((*path, k), f"unknown key{named} in {what}; expected one of "
                            f"{sorted(keys)}")
    for k in sorted(required):
        if k not in v:
            raise doc.error(path, f"{what} needs {k!r}")
    return v


def _list(doc: YamlDoc, path: tuple, v: Any, what: str) -> list:
    if v is None:
        return []
    if not isinstance(v, list):
        raise doc.error(path, f"{what} must be a list, got {_shape(v)}")
    return v


def box_segments(cx: float, cy: float, length: float, width: float, heading: float) -> list:
    """The four edges (x1, y1, x2, y2) of a box centred at (cx, cy), heading in rad."""
    c, s = math.cos(heading), math.sin(heading)
    hl, hw = length / 2.0, width / 2.0
    corners = [
        (cx + c * px - s * py, cy + s * px + c * py)
        for px, py in ((hl, hw), (-hl, hw), (-hl, -hw), (hl, -hw))
    ]
    return [(*corners[i], *corners[(i + 1) % 4]) for i in range(4)]


def world_from_doc(doc: YamlDoc) -> World:
    """Validate a parsed world document and build the :class:`World`.

    Raises:
        YamlSourceError: ``file:line: message`` for unknown keys, wrong types, bad sizes.
    """
    d = doc.data
    if d is None:
        d = {}
    _mapping(doc, (), d, "the world file", _TOP_KEYS, set())
    name = d.get("world", Path(doc.file).stem)
    if not isinstance(name, str):
        raise doc.error(("world",), f"world name must be text, got {_shape(name)}")
    segs: list[tuple[float, float, float, float]] = []
    low_s: list[bool] = []  # per segment: below the sonar plane
    low_c: list[bool] = []
    tex = _texture(doc, ("texture",), d.get("texture"), BLANK)
    tex_s: list[tuple[float, float, float]] = []  # per segment, per circle: seed, scale, contrast
    tex_c: list[tuple[float, float, float]] = []
    for i, w in enumerate(_list(doc, ("walls",), d.get("walls"), "walls")):
        p = ("walls", i)
        wt = tex
        if isinstance(w, dict):
            _mapping(doc, p, w, "wall", {"from", "to", "texture"}, {"from", "to"})
            wt = _texture(doc, (*p, "texture"), w.get("texture", "inherit"), tex)
            w, p0 = [w["from"], w["to"]], p
            a = _point(doc, (*p0, "from"), w[0], "wall start")
            b = _point(doc, (*p0, "to"), w[1], "wall end")
        elif not isinstance(w, list) or len(w) != 2:
            raise doc.error(p, f"wall must be a segment [[x1, y1], [x2, y2]] or {{from, to, "
                            f"texture}}, got {_shape(w)}")
        else:
            a = _point(doc, (*p, 0), w[0], "wall start")
            b = _point(doc, (*p, 1), w[1], "wall end")
        if a == b:
            raise doc.error(p, "wall has zero length")
        segs.append((*a, *b))
        low_s.append(False)
        tex_s.append(_element_texture(wt, i))
    for i, bx in enumerate(_list(doc, ("boxes",), d.get("boxes"), "boxes")):
        p = ("boxes", i)
        _mapping(doc, p, bx, "box", {"center", "size", "heading_deg", "low", "texture"},
                 {"center", "size"})
        c = _point(doc, (*p, "center"), bx["center"], "box center")
        size = bx["size"]
        if not isinstance(size, list) or len(size) != 2:
            raise doc.error((*p, "size"), f"box size must be [length, width] in m, got "
                            f"{_shape(size)}")
        ln = _num(doc, (*p, "size", 0), size[0], "box length")
        wd = _num(doc, (*p, "size", 1), size[1], "box width")
        if ln <= 0 or wd <= 0:
            raise doc.error((*p, "size"), f"box size must be positive, got [{ln:g}, {wd:g}]")
        h = _num(doc, (*p, "heading_deg"), bx.get("heading_deg", 0.0), "box heading_deg")
        segs.extend(box_segments(c[0], c[1], ln, wd, math.radians(h)))
        low_s.extend([_flag(doc, (*p, "low"), bx.get("low", False))] * 4)
        bt = _texture(doc, (*p, "texture"), bx.get("texture", "inherit"), tex)
        tex_s.extend(_element_texture(bt, 1000 + 4 * i + k) for k in range(4))
    circles: list[tuple[float, float, float]] = []
    for i, cc in enumerate(_list(doc, ("circles",), d.get("circles"), "circles")):
        p = ("circles", i)
        _mapping(doc, p, cc, "circle", {"center", "radius", "low", "texture"},
                 {"center", "radius"})
        c = _point(doc, (*p, "center"), cc["center"], "circle center")
        r = _num(doc, (*p, "radius"), cc["radius"], "circle radius")
        if r <= 0:
            raise doc.error((*p, "radius"), f"circle radius must be positive, got {r}")
        circles.append((*c, r))
        low_c.append(_flag(doc, (*p, "low"), cc.get("low", False)))
        ct = _texture(doc, (*p, "texture"), cc.get("texture", "inherit"), tex)
        tex_c.append(_element_texture(ct, 100000 + i))
    start = Pose()
    if "start" in d:
        s = _mapping(doc, ("start",), d["start"], "start", {"x", "y", "heading_deg"}, set())
        start = Pose(
            _num(doc, ("start", "x"), s.get("x", 0.0), "start x"),
            _num(doc, ("start", "y"), s.get("y", 0.0), "start y"),
            math.radians(_num(doc, ("start", "heading_deg"), s.get("heading_deg", 0.0), "heading")),
        )
    goal = None
    if "goal" in d:
        g = _mapping(doc, ("goal",), d["goal"], "goal", {"x", "y"}, {"x", "y"})
        goal = (_num(doc, ("goal", "x"), g["x"], "goal x"), _num(doc, ("goal", "y"), g["y"], "y"))
    seg_a, circ_a, amap = np.array(segs, float).reshape(-1, 4), np.array(circles, float), None
    low_sa, low_ca = np.array(low_s, bool), np.array(low_c, bool)
    tex_sa = np.array(tex_s, float).reshape(-1, 3)
    tex_ca = np.array(tex_c, float).reshape(-1, 3)
    if d.get("map") is not None:
        mw = _map_world(doc, d["map"])
        seg_a = np.concatenate((mw.segments, seg_a))
        circ_a = np.concatenate((mw.circles, circ_a.reshape(-1, 3)))
        low_sa = np.concatenate((np.zeros(len(mw.segments), bool), low_sa))
        low_ca = np.concatenate((np.zeros(len(mw.circles), bool), low_ca))
        tex_sa = np.concatenate((np.tile(np.array(BLANK), (len(mw.segments), 1)), tex_sa))
        tex_ca = np.concatenate((np.tile(np.array(BLANK), (len(mw.circles), 1)), tex_ca))
        amap = mw.aria_map
        if "start" not in d:
            start = mw.start
    odo = _odometry_error(doc, d["odometry_error"]) if "odometry_error" in d else None
    return World(name, seg_a, circ_a, start, goal, doc.file, low_sa, low_ca, aria_map=amap,
                 odometry_error=odo, seg_textures=tex_sa, circle_textures=tex_ca)


def _texture(doc: YamlDoc, path: tuple, v: Any,
             inherit: tuple[float, float, float]) -> tuple[float, float, float]:
    """A ``texture:`` mapping as (seed, scale m, contrast); null = blank; absent = ``inherit``."""
    if isinstance(v, str) and v == "inherit":
        return inherit
    if v is None:
        return BLANK
    m = _mapping(doc, path, v, "texture", _TEXTURE_KEYS, {"seed"})
    seed = m["seed"]
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2**31:
        raise doc.error((*path, "seed"), f"texture seed must be an integer 0..2^31-1, got "
                        f"{_shape(seed)}")
    scale = _num(doc, (*path, "scale_m"), m.get("scale_m", 0.1), "texture scale_m")
    if not 0.005 <= scale <= 10.0:
        raise doc.error((*path, "scale_m"), f"texture scale_m must be 0.005..10 m, got {scale:g}")
    con = _num(doc, (*path, "contrast"), m.get("contrast", 1.0), "texture contrast")
    if not 0.0 <= con <= 1.0:
        raise doc.error((*path, "contrast"), f"texture contrast must be 0..1, got {con:g}")
    return float(seed), scale, con


def _element_texture(t: tuple[float, float, float], k: int) -> tuple[float, float, float]:
    """The texture of element ``k``: its own seed (walls must not look alike), blank stays."""
    if t[0] < 0:
        return BLANK
    return float((int(t[0]) * 1_000_003 + k) % 2**31), t[1], t[2]


def _odometry_error(doc: YamlDoc, v: Any) -> dict[str, float]:
    """The ``odometry_error:`` mapping, checked (physics.odometry_error states the rules)."""
    from firmware_mock.physics import ODOMETRY_ERROR_KEYS, odometry_error

    m = _mapping(doc, ("odometry_error",), v, "odometry_error", set(ODOMETRY_ERROR_KEYS), set())
    out = {k: _num(doc, ("odometry_error", k), m[k], f"odometry_error {k}") for k in m}
    try:
        odometry_error(out)
    except ValueError as exc:
        raise doc.error(("odometry_error",), str(exc)) from None
    return out


def _flag(doc: YamlDoc, path: tuple, v: Any) -> bool:
    if not isinstance(v, bool):
        raise doc.error(path, f"low must be true or false, got {v!r}")
    return v


def _map_world(doc: YamlDoc, ref: Any) -> World:
    """The world of the ``map:`` a world file names (relative to that file)."""
    from firmware_mock.aria_map import load_map, map_world

    if not isinstance(ref, str) or not ref.strip():
        raise doc.error(("map",), f"map must be the path of a .map file, got {ref!r}")
    p = Path(ref).expanduser()
    if not p.is_absolute() and not doc.file.startswith("<"):
        p = Path(doc.file).parent / p
    if not p.is_file():
        raise doc.error(("map",), f"no such map file {ref!r} (looked for {p})")
    return map_world(load_map(p))


def load_world_text(text: str, file: str = "<string>") -> World:
    """Parse and validate world YAML ``text`` (``file`` names it in errors)."""
    return world_from_doc(load_yaml_text(text, file))


def load_world(name_or_path: str | Path | None = None) -> World:
    """Load a built-in world by name (``empty``, ``paper``, ``corridor``, ``obstacles``) or a file.

    ``None`` gives the empty world. A name that is neither built in nor an existing file
    raises :class:`~p2dx.yamlsource.YamlSourceError` listing the built-in names.
    """
    if name_or_path is None:
        return World()
    s = str(name_or_path)
    if s in BUILTIN_WORLDS:
        ref = resources.files("firmware_mock.data.worlds").joinpath(f"{s}.yaml")
        return load_world_text(ref.read_text(encoding="utf-8"), f"<built-in world {s}>")
    p = Path(s)
    if not p.exists():
        raise YamlSourceError(
            s, None, f"no such world file (built-in worlds: {', '.join(BUILTIN_WORLDS)})"
        )
    if p.suffix.lower() == ".map":
        from firmware_mock.aria_map import load_map, map_world

        return map_world(load_map(p))
    return world_from_doc(load_yaml(p))


def world_geometry(world: World | None) -> dict[str, Any]:
    """The world's obstacles as plain lists (m): segments [x1, y1, x2, y2], circles [cx, cy, r];
    with low obstacles also ``low_segments`` / ``low_circles``, the indices of those below the
    sonar plane; for a world on an ARIA map also ``map`` (:func:`firmware_mock.aria_map.map_record`:
    its places and forbidden zones, and how many of the first circles are its point cloud)."""
    if world is None:
        return {"name": "empty", "segments": [], "circles": []}
    geo: dict[str, Any] = {
        "name": world.name,
        "segments": world.segments.tolist(),
        "circles": world.circles.tolist(),
    }
    assert world.low_segments is not None
    assert world.low_circles is not None
    if world.low_segments.any() or world.low_circles.any():
        geo["low_segments"] = np.flatnonzero(world.low_segments).tolist()
        geo["low_circles"] = np.flatnonzero(world.low_circles).tolist()
    if world.aria_map is not None:
        from firmware_mock.aria_map import map_record

        geo["map"] = map_record(world.aria_map)
    return geo
