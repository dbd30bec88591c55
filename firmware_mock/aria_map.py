"""ARIA ``.map`` files (ArMap): a streaming parser, a writer, and the map as a mock world.

The format (docs/maps.md has the full reference): an intro line (``2D-Map``, ``2D-Map-Ex``,
``2D-Map-Ex2`` .. ``2D-Map-Ex4``), then metadata lines ``Key: value ...`` (``MinPos``,
``MaxPos``, ``NumPoints``, ``LineMinPos``, ``LineMaxPos``, ``NumLines``, ``Resolution``,
``MapInfo:`` type declarations, ``Cairn:`` objects, anything else kept as is), then the data
sections ``LINES`` (``x1 y1 x2 y2`` per line) and ``DATA`` (``x y`` per line). Coordinates in
the file are mm; everything this module hands out in metres says so (``_m``).

A ``Cairn:`` line is ``Cairn: Type X Y Theta "description" IconName "Name" [FX FY TX TY]
["more description"]``: X, Y in mm, Theta in degrees. Rectangles (``ForbiddenArea``,
``Sim.BoxObstacle``) have their from/to corners rotated by Theta about the *map origin* (ARIA's
rule), lines (``ForbiddenLine``) use from/to as they are.

The parser reads one line at a time (a map of a building holds 10^5 points) and reports every
problem as ``file:line: message`` (:class:`~p2dx.yamlsource.YamlSourceError`, like every other
input). Nothing in the file is executed. p2dx never imports this module; navfusion may (the map
is a world file format, like :mod:`firmware_mock.world`).
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from p2dx.yamlsource import YamlSourceError, YamlSourceErrors

if TYPE_CHECKING:
    from firmware_mock.world import World

INTROS = ("2D-Map", "2D-Map-Ex", "2D-Map-Ex2", "2D-Map-Ex3", "2D-Map-Ex4")
"""The map intro lines ARIA reads."""

PLACE_TYPES = ("Goal", "GoalWithHeading", "RobotHome", "Dock")
"""Cairn types that name a place a robot can be sent to or start from."""

RECT_TYPES = ("ForbiddenArea", "Sim.BoxObstacle")
"""Built-in cairn types that are rectangles (from/to corners plus a rotation)."""

BOX_TYPE = "Sim.BoxObstacle"
"""The cairn type MobileSim turns into a solid box."""

BOX_DECLARATION = ('SectorType', 'Name=Sim.BoxObstacle', '"Label=Box Obstacle"',
                   '"Desc=A box obstacle (simulators only)"', '"Sim.Obstacle=yes"')
"""The ``MapInfo:`` line the writer adds when a map has box obstacles (MobileSim makes a box
only of a declared sector type with ``Sim.Obstacle=yes``)."""

DEFAULT_POINT_MM = 20.0
"""Size (mm) of a DATA point as an obstacle when the map gives no ``Resolution``."""

MAX_ERRORS = 20
"""The parser stops after this many problems (a binary file would give one per line)."""

_COMPUTED = ("MinPos", "MaxPos", "NumPoints", "PointsAreSorted", "LineMinPos", "LineMaxPos",
             "NumLines", "LinesAreSorted", "Resolution")
_TOKEN = re.compile(r'"[^"]*"|[^\s"]+|"')
_KEY = re.compile(r"^([A-Za-z][A-Za-z0-9_.]*):(\s|$)")


@dataclass(frozen=True)
class MapObject:
    """One ``Cairn:`` object. Positions in mm and degrees as in the file (``*_m`` in m/rad).

    Attributes:
        type: cairn type (``Goal``, ``RobotHome``, ``ForbiddenArea``...).
        x_mm, y_mm, theta_deg: the cairn pose (mm, mm, deg).
        description: the first quoted field (ARIA keeps it; usually empty).
        icon: the icon field (usually ``ICON``).
        name: the label (a goal's name).
        from_to: (fx, fy, tx, ty) in mm for lines and rectangles, else None.
        extra: tokens after the fixed fields, kept verbatim for the writer.
        line: line of the file (not compared).
    """

    type: str
    x_mm: float
    y_mm: float
    theta_deg: float
    description: str = ""
    icon: str = "ICON"
    name: str = ""
    from_to: tuple[float, float, float, float] | None = None
    extra: tuple[str, ...] = ()
    line: int | None = field(default=None, compare=False)

    @property
    def pose_m(self) -> tuple[float, float, float]:
        """The cairn pose (x m, y m, theta rad)."""
        return self.x_mm / 1000.0, self.y_mm / 1000.0, math.radians(self.theta_deg)

    def corners_m(self) -> list[tuple[float, float]]:
        """The rectangle's four corners (m): from/to rotated by theta about the map origin."""
        if self.from_to is None:
            return []
        fx, fy, tx, ty = (v / 1000.0 for v in self.from_to)
        c, s = math.cos(math.radians(self.theta_deg)), math.sin(math.radians(self.theta_deg))
        return [(px * c - py * s, px * s + py * c) for px, py in ((fx, fy), (tx, fy), (tx, ty),
                                                                  (fx, ty))]

    def segment_m(self) -> tuple[float, float, float, float] | None:
        """A line object's end points (m), or None."""
        if self.from_to is None:
            return None
        fx, fy, tx, ty = self.from_to
        return fx / 1000.0, fy / 1000.0, tx / 1000.0, ty / 1000.0


@dataclass(frozen=True)
class Place:
    """A named place of a map, in metres: ``theta`` (rad) is None for a plain ``Goal``."""

    name: str
    kind: str
    x: float
    y: float
    theta: float | None
    line: int | None = None


@dataclass
class AriaMap:
    """A parsed map. Coordinates in mm, as in the file.

    Attributes:
        intro: the first line (``2D-Map``...).
        resolution_mm: ``Resolution`` (mm) or None.
        metadata: other metadata lines, in order, as (key, rest of the line).
        map_info: ``MapInfo:`` lines as token tuples (class first, then ``Key=Value`` tokens).
        objects: the ``Cairn:`` objects in file order.
        lines: (N, 4) float array, LINES x1, y1, x2, y2 (mm).
        points: (M, 2) float array, DATA x, y (mm).
        source: the file it came from.
    """

    intro: str = "2D-Map"
    resolution_mm: float | None = None
    metadata: list[tuple[str, str]] = field(default_factory=list)
    map_info: list[tuple[str, ...]] = field(default_factory=list)
    objects: list[MapObject] = field(default_factory=list)
    lines: np.ndarray = field(default_factory=lambda: np.zeros((0, 4)))
    points: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    source: str = "<map>"

    def __post_init__(self) -> None:
        self.lines = np.asarray(self.lines, dtype=float).reshape(-1, 4)
        self.points = np.asarray(self.points, dtype=float).reshape(-1, 2)

    def same_as(self, other: AriaMap) -> bool:
        """True if both maps hold the same content (the source file aside)."""
        return (self.intro == other.intro and self.resolution_mm == other.resolution_mm
                and self.metadata == other.metadata and self.map_info == other.map_info
                and self.objects == other.objects and np.array_equal(self.lines, other.lines)
                and np.array_equal(self.points, other.points))

    # ------------------------------------------------------------------ what a map means
    def places(self) -> dict[str, Place]:
        """Named places (goals, homes, docks) by name, in file order (unnamed ones left out)."""
        out: dict[str, Place] = {}
        for o in self.objects:
            if o.type in PLACE_TYPES and o.name:
                x, y, th = o.pose_m
                out[o.name] = Place(o.name, o.type, x, y, None if o.type == "Goal" else th,
                                    o.line)
        return out

    def goal_names(self) -> list[str]:
        """Names of the ``Goal`` and ``GoalWithHeading`` objects, in file order."""
        return [p.name for p in self.places().values() if p.kind.startswith("Goal")]

    def home_pose(self) -> tuple[float, float, float] | None:
        """Where a simulator puts the robot: the first ``RobotHome``, else the first
        ``Dock`` (x m, y m, theta rad); None if the map has neither (then the origin)."""
        for kind in ("RobotHome", "Dock"):
            for o in self.objects:
                if o.type == kind:
                    return o.pose_m
        return None

    def declared(self) -> dict[str, tuple[str, dict[str, str]]]:
        """``MapInfo`` type declarations: type name -> (class, {param: value}) (unquoted)."""
        out: dict[str, tuple[str, dict[str, str]]] = {}
        for toks in self.map_info:
            params = dict(t.strip('"').partition("=")[::2] for t in toks[1:] if "=" in t)
            if "Name" in params:
                out[params["Name"]] = (toks[0], params)
        return out

    def box_objects(self) -> list[MapObject]:
        """Cairns that are solid boxes: ``Sim.BoxObstacle``, and any sector type declared
        with ``Sim.Obstacle=yes`` (as MobileSim reads the declarations)."""
        solid = {BOX_TYPE}
        for name, (cls, params) in self.declared().items():
            if cls == "SectorType" and params.get("Sim.Obstacle", "").lower() in ("yes", "true"):
                solid.add(name)
        return [o for o in self.objects if o.type in solid and o.from_to is not None]

    def forbidden_lines_m(self) -> list[tuple[float, float, float, float]]:
        """``ForbiddenLine`` segments (m)."""
        return [s for o in self.objects if o.type == "ForbiddenLine"
                if (s := o.segment_m()) is not None]

    def forbidden_areas_m(self) -> list[list[tuple[float, float]]]:
        """``ForbiddenArea`` rectangles as four corners each (m)."""
        return [o.corners_m() for o in self.objects
                if o.type == "ForbiddenArea" and o.from_to is not None]

    def point_radius_m(self) -> float:
        """Radius (m) of a DATA point as an obstacle: half the map resolution (a point stands
        for one occupied cell of the grid the map was made at)."""
        return (self.resolution_mm or DEFAULT_POINT_MM) / 2000.0

    def bounds_m(self) -> tuple[float, float, float, float] | None:
        """(xmin, ymin, xmax, ymax) (m) of lines, points and objects; None if empty."""
        xs: list[np.ndarray] = []
        ys: list[np.ndarray] = []
        if len(self.lines):
            xs += [self.lines[:, 0], self.lines[:, 2]]
            ys += [self.lines[:, 1], self.lines[:, 3]]
        if len(self.points):
            xs.append(self.points[:, 0])
            ys.append(self.points[:, 1])
        for o in self.objects:
            xs.append(np.array([o.x_mm]))
            ys.append(np.array([o.y_mm]))
        if not xs:
            return None
        x, y = np.concatenate(xs), np.concatenate(ys)
        return (float(x.min()) / 1000, float(y.min()) / 1000, float(x.max()) / 1000,
                float(y.max()) / 1000)


# ---------------------------------------------------------------------- parsing
def _tokens(text: str) -> list[str] | None:
    """Whitespace-separated tokens, a double-quoted run being one token; None if a quote is
    not closed."""
    toks = _TOKEN.findall(text)
    return None if any(t == '"' for t in toks) else toks


def _unquote(tok: str) -> str:
    return tok[1:-1] if len(tok) >= 2 and tok[0] == tok[-1] == '"' else tok


def _number(tok: str) -> float | None:
    try:
        v = float(tok)
    except ValueError:
        return None
    return v if math.isfinite(v) else None


def _cairn(toks: list[str], line: int) -> MapObject | str:
    """A ``Cairn:`` line's tokens (after the key) -> MapObject, or what is wrong."""
    if len(toks) < 7:
        return (f"a Cairn needs at least 7 fields (Type X Y Theta \"desc\" Icon \"Name\"), "
                f"got {len(toks)}")
    nums = [_number(t) for t in toks[1:4]]
    for what, tok, v in zip(("X (mm)", "Y (mm)", "Theta (deg)"), toks[1:4], nums, strict=True):
        if v is None:
            return f"Cairn {toks[0]}: {what} must be a number, got {tok!r}"
    from_to = None
    rest = toks[7:]
    if len(toks) >= 11:
        ft = [_number(t) for t in toks[7:11]]
        if any(v is None for v in ft):
            return f"Cairn {toks[0]}: from/to corners (mm) must be 4 numbers, got {toks[7:11]}"
        from_to = tuple(ft)  # type: ignore[assignment]
        rest = toks[11:]
    elif toks[0] in RECT_TYPES or toks[0] == "ForbiddenLine":
        return f"Cairn {toks[0]} needs from/to corners FX FY TX TY (mm) after the name"
    x, y, th = nums
    assert x is not None
    assert y is not None
    assert th is not None
    return MapObject(toks[0], x, y, th, _unquote(toks[4]), toks[5], _unquote(toks[6]),
                     from_to, tuple(rest), line)


def iter_map_lines(path: str | Path) -> Iterator[str]:
    """The lines of a map file, read lazily (UTF-8, undecodable bytes replaced)."""
    with open(path, encoding="utf-8", errors="replace", newline="") as f:
        yield from f


def parse_map(lines: Iterable[str], file: str = "<map>") -> AriaMap:
    """Parse a map from an iterable of text lines (streamed: one line at a time).

    Raises:
        YamlSourceError: ``file:line: message`` for every problem (at most
            :data:`MAX_ERRORS`): a missing intro, a metadata line that is not ``Key: ...``,
            a malformed Cairn, a data line with the wrong count of numbers, a repeated place
            name, a section ARIA does not know.
    """
    errors: list[YamlSourceError] = []
    m = AriaMap(source=file)

    def err(n: int | None, msg: str) -> None:
        errors.append(YamlSourceError(file, n, msg))
        if len(errors) >= MAX_ERRORS:
            raise YamlSourceErrors(errors)

    seg: list[list[float]] = []
    pts: list[list[float]] = []
    section: str | None = None  # None (metadata), "LINES" or "DATA"
    seen_intro = False
    named: dict[str, int | None] = {}
    n = 0
    for n, raw in enumerate(lines, start=1):
        text = raw.strip()
        if not text:
            continue  # ARIA ignores blank lines
        if not seen_intro:
            if text not in INTROS:
                err(n, f"not an ARIA map: the first line must be one of {', '.join(INTROS)}, "
                    f"got {text[:40]!r}")
                raise YamlSourceErrors(errors)
            m.intro, seen_intro = text, True
            continue
        if text in ("LINES", "DATA"):
            section = text
            continue
        if section is not None:
            parts = text.split()
            want = 4 if section == "LINES" else 2
            vals = [_number(p) for p in parts]
            if len(parts) != want or any(v is None for v in vals):
                if _KEY.match(text) or re.fullmatch(r"\w+_(LINES|DATA)", text):
                    err(n, f"{text.split()[0]!r} after the {section} section: metadata goes "
                        f"before LINES / DATA (sensor sections of 2D-Map-Ex are not supported)")
                else:
                    err(n, f"{section} line must be {want} numbers (mm), got {text[:60]!r}")
                continue
            (seg if section == "LINES" else pts).append(vals)  # type: ignore[arg-type]
            continue
        km = _KEY.match(text)
        if km is None:
            err(n, f"expected 'Key: value' metadata, LINES or DATA, got {text[:60]!r}")
            continue
        key, rest = km.group(1), text[km.end():].strip()
        if key == "Resolution":
            v = _number(rest)
            if v is None or v <= 0:
                err(n, f"Resolution must be a positive number (mm), got {rest!r}")
            else:
                m.resolution_mm = v
            continue
        if key in _COMPUTED:
            continue  # recomputed from the data (ARIA advises not to rely on them)
        if key in ("Cairn", "MapInfo"):
            toks = _tokens(rest)
            if toks is None:
                err(n, f"{key}: a double quote is not closed")
                continue
            if key == "MapInfo":
                if not toks:
                    err(n, "MapInfo: needs a class (GoalType, SectorType...) and Name=...")
                else:
                    m.map_info.append(tuple(toks))
                continue
            obj = _cairn(toks, n)
            if isinstance(obj, str):
                err(n, obj)
                continue
            if obj.type in PLACE_TYPES and obj.name:
                if obj.name in named:
                    err(n, f"place name {obj.name!r} is already used at line {named[obj.name]}")
                    continue
                named[obj.name] = n
            m.objects.append(obj)
            continue
        m.metadata.append((key, rest))
    if not seen_intro:
        err(n or None, "empty map file (expected a 2D-Map line)")
    if errors:
        raise YamlSourceErrors(errors)
    m.lines = np.array(seg, dtype=float).reshape(-1, 4)
    m.points = np.array(pts, dtype=float).reshape(-1, 2)
    return m


BUILTIN_MAPS = ("office",)
"""Maps shipped with the mock (``firmware_mock/data/maps/<name>.map``)."""


def map_path(name_or_path: str | Path) -> Path:
    """The file of a built-in map name (:data:`BUILTIN_MAPS`) or the path itself."""
    s = str(name_or_path)
    if s in BUILTIN_MAPS and not Path(s).exists():
        return Path(str(resources.files("firmware_mock.data.maps").joinpath(f"{s}.map")))
    return Path(s).expanduser()


def load_map(path: str | Path) -> AriaMap:
    """Parse the map file at ``path`` or the built-in map of that name (streamed).

    Raises:
        YamlSourceError: ``file:line: message`` problems, or a missing file (listing the
            built-in maps).
    """
    p = map_path(path)
    if not p.is_file():
        raise YamlSourceError(str(path), None, f"no such map file (built-in maps: "
                              f"{', '.join(BUILTIN_MAPS)})")
    try:
        return parse_map(iter_map_lines(p), str(p))
    except OSError as exc:
        raise YamlSourceError(str(path), None, f"cannot read the map: {exc}") from None


def parse_map_text(text: str, file: str = "<map>") -> AriaMap:
    """:func:`parse_map` of a string."""
    return parse_map(text.splitlines(), file)


# ---------------------------------------------------------------------- writing
def _fmt(v: float) -> str:
    """A coordinate (mm) as ARIA writes it: whole millimetres."""
    return str(int(round(v)))


def _angle(v: float) -> str:
    return f"{v:.6f}"


def _quote(s: str) -> str:
    return f'"{s}"'


def object_line(o: MapObject) -> str:
    """The ``Cairn:`` line of an object."""
    parts = [o.type, _fmt(o.x_mm), _fmt(o.y_mm), _angle(o.theta_deg), _quote(o.description),
             o.icon, _quote(o.name)]
    if o.from_to is not None:
        parts += [_fmt(v) for v in o.from_to]
    return "Cairn: " + " ".join([*parts, *o.extra])


def iter_map_text(m: AriaMap) -> Iterator[str]:
    """The map's lines (without newlines), header counts and bounds recomputed from the data;
    LINES and DATA sorted (as the header then says)."""
    lines = np.rint(m.lines).astype(np.int64) if len(m.lines) else np.zeros((0, 4), np.int64)
    pts = np.rint(m.points).astype(np.int64) if len(m.points) else np.zeros((0, 2), np.int64)
    if len(pts):
        pts = pts[np.lexsort((pts[:, 1], pts[:, 0]))]
    if len(lines):
        lines = lines[np.lexsort((lines[:, 3], lines[:, 2], lines[:, 1], lines[:, 0]))]
    yield m.intro
    if len(pts):
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        yield f"MinPos: {lo[0]} {lo[1]}"
        yield f"MaxPos: {hi[0]} {hi[1]}"
    yield f"NumPoints: {len(pts)}"
    yield "PointsAreSorted: true"
    if len(lines):
        ends = np.concatenate((lines[:, :2], lines[:, 2:]))
        lo, hi = ends.min(axis=0), ends.max(axis=0)
        yield f"LineMinPos: {lo[0]} {lo[1]}"
        yield f"LineMaxPos: {hi[0]} {hi[1]}"
    yield f"NumLines: {len(lines)}"
    yield "LinesAreSorted: true"
    if m.resolution_mm is not None:
        r = m.resolution_mm
        yield f"Resolution: {int(r) if float(r).is_integer() else r}"
    for key, rest in m.metadata:
        yield f"{key}: {rest}".rstrip()
    infos = list(m.map_info)
    if any(o.type == BOX_TYPE for o in m.objects) and BOX_TYPE not in m.declared():
        infos.append(BOX_DECLARATION)
    for toks in infos:
        yield "MapInfo: " + " ".join(toks)
    for o in m.objects:
        yield object_line(o)
    yield "LINES"
    for r in lines:
        yield f"{r[0]} {r[1]} {r[2]} {r[3]}"
    yield "DATA"
    for r in pts:
        yield f"{r[0]} {r[1]}"


def map_text(m: AriaMap) -> str:
    """The whole map file as text (``\\n`` line ends, as ARIA writes on every platform)."""
    return "\n".join(iter_map_text(m)) + "\n"


def write_map(m: AriaMap, path: str | Path) -> None:
    """Write the map file (streamed line by line)."""
    with open(path, "w", encoding="utf-8", newline="\n") as f:
        for line in iter_map_text(m):
            f.write(line + "\n")


def canonical(m: AriaMap) -> AriaMap:
    """The map as :func:`map_text` writes it and :func:`parse_map` reads it back: whole mm,
    sorted data (so ``canonical(m).same_as(parse_map_text(map_text(m)))``)."""
    return parse_map_text(map_text(m), m.source)


# ---------------------------------------------------------------------- the map as a world
def map_segments_m(m: AriaMap) -> np.ndarray:
    """(N, 4) segments (m) a simulator makes solid: LINES (zero-length ones left out, they
    stop nothing) and the four edges of every box obstacle."""
    s = m.lines / 1000.0
    if len(s):
        s = s[np.hypot(s[:, 2] - s[:, 0], s[:, 3] - s[:, 1]) > 0.0]
    edges = []
    for o in m.box_objects():
        c = o.corners_m()
        edges += [(*c[k], *c[(k + 1) % 4]) for k in range(4)]
    return np.concatenate((s.reshape(-1, 4), np.array(edges, float).reshape(-1, 4)))


def map_circles_m(m: AriaMap) -> np.ndarray:
    """(M, 3) DATA points as small discs (x m, y m, r m): MobileSim makes every point of the
    cloud an obstacle one map cell across (:meth:`AriaMap.point_radius_m`).

    Points within one radius of a LINES segment are left out: they are the scan the line was
    drawn through, the line already stops whatever they would (the surface moves by at most
    the radius, 50 mm at a 100 mm resolution), and a map's walls are most of its points -- the
    sonar and the collision test then work on a few discs instead of thousands."""
    r = m.point_radius_m()
    p = m.points / 1000.0
    if not len(p):
        return np.zeros((0, 3))
    keep = np.ones(len(p), bool)
    for x1, y1, x2, y2 in m.lines / 1000.0:  # one vectorised pass per line
        ex, ey = x2 - x1, y2 - y1
        l2 = ex * ex + ey * ey
        if l2 <= 0:
            continue
        u = np.clip(((p[:, 0] - x1) * ex + (p[:, 1] - y1) * ey) / l2, 0.0, 1.0)
        keep &= np.hypot(p[:, 0] - (x1 + u * ex), p[:, 1] - (y1 + u * ey)) > r
    p = p[keep]
    return np.column_stack((p, np.full(len(p), r)))


def map_world(m: AriaMap, name: str | None = None) -> World:
    """The mock's :class:`~firmware_mock.world.World` of a map: lines and box obstacles as
    segments, the point cloud as discs, the start at :meth:`AriaMap.home_pose` (else the
    origin); the map itself in ``World.aria_map``."""
    from firmware_mock.world import Pose, World

    home = m.home_pose()
    return World(name or Path(m.source).stem, map_segments_m(m), map_circles_m(m),
                 Pose(*home) if home else Pose(), None, m.source, aria_map=m)


def map_record(m: AriaMap) -> dict:
    """What a log header keeps of a map besides its obstacles (m, rad): the file, the places
    (name, kind, x, y, theta or None), forbidden lines [x1, y1, x2, y2] and areas (corner
    lists), and ``points``: how many of the world geometry's first circles are the map's
    DATA points (:func:`map_circles_m`, which :func:`map_world` puts first; a plot draws them
    as a cloud)."""
    return {
        "source": m.source,
        "points": int(len(map_circles_m(m))),
        "places": [{"name": p.name, "kind": p.kind, "x": p.x, "y": p.y, "theta": p.theta}
                   for p in m.places().values()],
        "forbidden_lines": [list(s) for s in m.forbidden_lines_m()],
        "forbidden_areas": [[list(c) for c in a] for a in m.forbidden_areas_m()],
    }


def world_map(world: World, *, resolution_mm: float = 20.0, circle_sides: int = 16) -> AriaMap:
    """A map of a YAML world that MobileSim opens: segments as LINES, circles as regular
    polygons of ``circle_sides`` LINES (MobileSim has no circles), the start as RobotHome,
    the world's goal as a Goal named ``goal``."""
    segs = [tuple(r) for r in np.asarray(world.segments, float) * 1000.0]
    for cx, cy, r in np.asarray(world.circles, float) * 1000.0:
        # circumscribed polygon: the disc stays inside, so nothing gets smaller
        rr = r / math.cos(math.pi / circle_sides)
        a = [2 * math.pi * k / circle_sides for k in range(circle_sides + 1)]
        segs += [(cx + rr * math.cos(a[k]), cy + rr * math.sin(a[k]),
                  cx + rr * math.cos(a[k + 1]), cy + rr * math.sin(a[k + 1]))
                 for k in range(circle_sides)]
    st = world.start
    objs = [MapObject("RobotHome", st.x * 1000, st.y * 1000, math.degrees(st.theta),
                      name="home")]
    if world.goal is not None:
        objs.append(MapObject("Goal", world.goal[0] * 1000, world.goal[1] * 1000, 0.0,
                              name="goal"))
    return AriaMap(resolution_mm=resolution_mm, objects=objs,
                   lines=np.array(segs, float).reshape(-1, 4), source=world.source)


__all__ = [
    "BUILTIN_MAPS", "AriaMap", "MapObject", "Place", "canonical", "iter_map_text", "load_map",
    "map_path", "map_record", "map_text", "map_world", "parse_map", "parse_map_text",
    "world_map", "write_map",
]
