"""Worlds for the mock robot: walls, boxes and circles in metres, loaded from YAML.

File format (design.md, "Files a user writes")::

    world: paper-lab                                   # name (optional, text)
    walls:   [[[-1, -1.5], [16, -1.5]], ...]           # segments [[x1, y1], [x2, y2]] (m)
    boxes:   [{center: [6, 0.3], size: [0.6, 0.6], heading_deg: 0}]   # size = [length, width]
    circles: [{center: [11, 3], radius: 0.3}]
    start:   {x: 0, y: 0, heading_deg: 0}              # optional true start pose
    goal:    {x: 15, y: 5}                             # optional, informative only

Geometry: every box becomes its four edge segments; ray casting and clearance queries work
on one segment array and one circle array (numpy, vectorised over rays x obstacles).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from p2dx.yamlsource import YamlDoc, YamlSourceError, load_yaml, load_yaml_text

BUILTIN_WORLDS = ("empty", "paper", "corridor", "obstacles")

_TOP_KEYS = {"world", "walls", "boxes", "circles", "start", "goal"}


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
    (M, 3) array of cx, cy, r.
    """

    name: str = "empty"
    segments: np.ndarray = field(default_factory=lambda: np.zeros((0, 4)))
    circles: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    start: Pose = field(default_factory=Pose)
    goal: tuple[float, float] | None = None
    source: str = "<built-in>"

    def __post_init__(self) -> None:
        self.segments = np.asarray(self.segments, dtype=float).reshape(-1, 4)
        self.circles = np.asarray(self.circles, dtype=float).reshape(-1, 3)
        s = self.segments
        self._sx, self._sy = s[:, 0], s[:, 1]
        self._ex, self._ey = s[:, 2] - s[:, 0], s[:, 3] - s[:, 1]
        self._elen2 = np.maximum(self._ex * self._ex + self._ey * self._ey, 1e-18)
        self._seg_list = [tuple(map(float, r)) for r in s]
        self._circ_list = [tuple(map(float, r)) for r in self.circles]

    # ------------------------------------------------------------------ ray casting
    def raycast(
        self,
        ox: np.ndarray | float,
        oy: np.ndarray | float,
        angle: np.ndarray | float,
        max_range: float = math.inf,
    ) -> np.ndarray:
        """Distance (m) along each ray to the first obstacle, ``inf`` if none within range.

        ``ox``, ``oy`` (m) and ``angle`` (rad, world frame) broadcast to one shape (the rays).
        A ray starting inside a circle or exactly on a segment reports 0.
        """
        ox, oy, angle = np.broadcast_arrays(
            np.asarray(ox, dtype=float), np.asarray(oy, dtype=float), np.asarray(angle, float)
        )
        shape = ox.shape
        ox, oy, angle = ox.reshape(-1, 1), oy.reshape(-1, 1), angle.reshape(-1, 1)
        dx, dy = np.cos(angle), np.sin(angle)
        best = np.full((ox.shape[0],), math.inf)
        if len(self._sx):
            # Ray o + t d, segment s + u e: solve with 2D cross products.
            wx, wy = self._sx - ox, self._sy - oy  # (R, N)
            den = dx * self._ey - dy * self._ex
            with np.errstate(divide="ignore", invalid="ignore"):
                t = (wx * self._ey - wy * self._ex) / den
                u = (wx * dy - wy * dx) / den
            ok = (np.abs(den) > 1e-12) & (t >= 0.0) & (u >= 0.0) & (u <= 1.0)
            t = np.where(ok, t, math.inf)
            best = np.minimum(best, t.min(axis=1))
        if len(self.circles):
            cx, cy, r = self.circles[:, 0], self.circles[:, 1], self.circles[:, 2]
            fx, fy = ox - cx, oy - cy  # (R, M)
            b = fx * dx + fy * dy
            c = fx * fx + fy * fy - r * r
            disc = b * b - c
            with np.errstate(invalid="ignore"):
                sq = np.sqrt(np.where(disc >= 0, disc, np.nan))
            t1 = -b - sq
            t2 = -b + sq
            tc = np.where(c <= 0, 0.0, np.where(t1 >= 0, t1, math.inf))
            tc = np.where((disc >= 0) & (t2 >= 0), tc, math.inf)
            best = np.minimum(best, np.nan_to_num(tc, nan=math.inf).min(axis=1))
        best = np.where(best <= max_range, best, math.inf)
        return best.reshape(shape)

    # ------------------------------------------------------------------ clearance
    def clearance(self, x: float, y: float) -> tuple[float, float, float]:
        """Distance (m) from the point to the nearest obstacle surface, and that surface point.

        Returns (distance, px, py); (inf, nan, nan) in an empty world. Plain Python: called
        once per physics step at most, cheaper than numpy for a few dozen obstacles.
        """
        best = math.inf
        bx = by = math.nan
        for x1, y1, x2, y2 in self._seg_list:
            ex, ey = x2 - x1, y2 - y1
            l2 = ex * ex + ey * ey
            u = 0.0 if l2 <= 0 else ((x - x1) * ex + (y - y1) * ey) / l2
            u = 0.0 if u < 0.0 else 1.0 if u > 1.0 else u
            px, py = x1 + u * ex, y1 + u * ey
            d = math.hypot(x - px, y - py)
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
        return best, bx, by

    def collides(self, x: float, y: float, radius: float) -> bool:
        """True if a disc of ``radius`` (m) at (x, y) touches an obstacle."""
        return self.clearance(x, y)[0] < radius


# ---------------------------------------------------------------------- loading
def _num(doc: YamlDoc, path: tuple, v: Any, what: str) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise doc.error(path, f"{what} must be a number (m), got {type(v).__name__} {v!r}")
    if not math.isfinite(v):
        raise doc.error(path, f"{what} must be finite, got {v!r}")
    return float(v)


def _point(doc: YamlDoc, path: tuple, v: Any, what: str) -> tuple[float, float]:
    if not isinstance(v, list) or len(v) != 2:
        raise doc.error(path, f"{what} must be a point [x, y] in metres, got {v!r}")
    return _num(doc, (*path, 0), v[0], f"{what} x"), _num(doc, (*path, 1), v[1], f"{what} y")


def _mapping(doc: YamlDoc, path: tuple, v: Any, what: str, keys: set[str], required: set[str]):
    if not isinstance(v, dict):
        raise doc.error(path, f"{what} must be a mapping, got {v!r}")
    for k in v:
        if k not in keys:
            raise doc.error(
                (*path, k), f"unknown key {k!r} in {what}; expected one of {sorted(keys)}"
            )
    for k in sorted(required):
        if k not in v:
            raise doc.error(path, f"{what} needs {k!r}")
    return v


def _list(doc: YamlDoc, path: tuple, v: Any, what: str) -> list:
    if v is None:
        return []
    if not isinstance(v, list):
        raise doc.error(path, f"{what} must be a list, got {type(v).__name__}")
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
        raise doc.error(("world",), f"world name must be text, got {name!r}")
    segs: list[tuple[float, float, float, float]] = []
    for i, w in enumerate(_list(doc, ("walls",), d.get("walls"), "walls")):
        p = ("walls", i)
        if not isinstance(w, list) or len(w) != 2:
            raise doc.error(p, f"wall must be a segment [[x1, y1], [x2, y2]], got {w!r}")
        a = _point(doc, (*p, 0), w[0], "wall start")
        b = _point(doc, (*p, 1), w[1], "wall end")
        if a == b:
            raise doc.error(p, "wall has zero length")
        segs.append((*a, *b))
    for i, bx in enumerate(_list(doc, ("boxes",), d.get("boxes"), "boxes")):
        p = ("boxes", i)
        _mapping(doc, p, bx, "box", {"center", "size", "heading_deg"}, {"center", "size"})
        c = _point(doc, (*p, "center"), bx["center"], "box center")
        size = bx["size"]
        if not isinstance(size, list) or len(size) != 2:
            raise doc.error((*p, "size"), f"box size must be [length, width] in m, got {size!r}")
        ln = _num(doc, (*p, "size", 0), size[0], "box length")
        wd = _num(doc, (*p, "size", 1), size[1], "box width")
        if ln <= 0 or wd <= 0:
            raise doc.error((*p, "size"), f"box size must be positive, got {size!r}")
        h = _num(doc, (*p, "heading_deg"), bx.get("heading_deg", 0.0), "box heading_deg")
        segs.extend(box_segments(c[0], c[1], ln, wd, math.radians(h)))
    circles: list[tuple[float, float, float]] = []
    for i, cc in enumerate(_list(doc, ("circles",), d.get("circles"), "circles")):
        p = ("circles", i)
        _mapping(doc, p, cc, "circle", {"center", "radius"}, {"center", "radius"})
        c = _point(doc, (*p, "center"), cc["center"], "circle center")
        r = _num(doc, (*p, "radius"), cc["radius"], "circle radius")
        if r <= 0:
            raise doc.error((*p, "radius"), f"circle radius must be positive, got {r}")
        circles.append((*c, r))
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
    return World(name, np.array(segs, float), np.array(circles, float), start, goal, doc.file)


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
    return world_from_doc(load_yaml(p))
