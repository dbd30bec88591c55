"""The ARIA map in memory: :class:`AriaMap`, its ``Cairn:`` objects and named places, and the
format's constants. Positions in mm and degrees as in the file; ``*_m`` methods give m / rad."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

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
