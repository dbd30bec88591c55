"""The world families: seeded layouts, one pure function each (docs/worlds.md).

Every generator takes a ``numpy.random.Generator`` and returns a :class:`Layout` in metres and
degrees, already rounded to the millimetre the YAML files hold, so the checked world is the
written one. A layout may be unpassable: :mod:`navfusion.worldgen.generate` checks it and asks
the generator again with the same generator state moved on.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from firmware_mock.world import box_segments

Point = tuple[float, float]


def _r(v: float) -> float:
    """Round to the millimetre (what the files hold)."""
    return round(float(v), 3) + 0.0  # + 0.0: no "-0.0" in a file


@dataclass
class Layout:
    """One world: walls (segments, m), boxes (centre x, y, length, width in m, heading deg),
    circles (centre x, y, radius in m), start (x, y m, heading deg), goal (x, y m) and the
    bounds (xmin, ymin, xmax, ymax; m) the passage search stays in. ``notes`` says what was
    drawn (written as a comment in the world file)."""

    walls: list[tuple[float, float, float, float]] = field(default_factory=list)
    boxes: list[tuple[float, float, float, float, float]] = field(default_factory=list)
    circles: list[tuple[float, float, float]] = field(default_factory=list)
    start: tuple[float, float, float] = (0.0, 0.0, 0.0)
    goal: Point = (0.0, 0.0)
    bounds: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    notes: str = ""
    texture: tuple[int, float] | None = None
    """(seed, cell size m) of the world's wall texture (the simulated camera's view), or None:
    blank walls. A textured world's mission gets a ``camera:`` section (docs/flow.md)."""

    def wall(self, x1: float, y1: float, x2: float, y2: float) -> None:
        self.walls.append((_r(x1), _r(y1), _r(x2), _r(y2)))

    def box(self, cx: float, cy: float, length: float, width: float, heading: float = 0.0) -> None:
        self.boxes.append((_r(cx), _r(cy), _r(length), _r(width), _r(heading)))

    def circle(self, cx: float, cy: float, r: float) -> None:
        self.circles.append((_r(cx), _r(cy), _r(r)))

    def rect(self, x0: float, y0: float, x1: float, y1: float) -> None:
        """Four walls round the rectangle (m)."""
        self.wall(x0, y0, x1, y0)
        self.wall(x1, y0, x1, y1)
        self.wall(x1, y1, x0, y1)
        self.wall(x0, y1, x0, y0)
        self.bounds = (_r(x0 - 0.5), _r(y0 - 0.5), _r(x1 + 0.5), _r(y1 + 0.5))

    def place(self, start: tuple[float, float, float], goal: Point) -> None:
        self.start = (_r(start[0]), _r(start[1]), _r(start[2]))
        self.goal = (_r(goal[0]), _r(goal[1]))

    def segments(self) -> np.ndarray:
        """Walls plus box edges as an (N, 4) array (m), as the mock builds them."""
        segs = [*self.walls]
        for cx, cy, ln, wd, h in self.boxes:
            segs.extend(box_segments(cx, cy, ln, wd, math.radians(h)))
        return np.array(segs, float).reshape(-1, 4)

    def circle_array(self) -> np.ndarray:
        return np.array(self.circles, float).reshape(-1, 3)


def _u(rng: np.random.Generator, lo: float, hi: float) -> float:
    return float(rng.uniform(lo, hi))


def corridor(rng: np.random.Generator) -> Layout:
    """A straight corridor 2.2-4 m wide, 10-16 m long, 1-3 obstacles on the centre line."""
    w, length = _u(rng, 2.2, 4.0), _u(rng, 10.0, 16.0)
    lay = Layout(notes=f"corridor {w:.2f} m wide, {length:.1f} m long")
    lay.rect(-1.0, -w / 2, length + 1.0, w / 2)
    n = int(rng.integers(1, 4))
    for x in np.sort(rng.uniform(2.5, length - 2.0, n)):
        size = _u(rng, 0.3, min(0.8, w - 1.4))
        if rng.random() < 0.5:
            lay.box(x, _u(rng, -0.1, 0.1), size, size, _u(rng, 0, 90))
        else:
            lay.circle(x, _u(rng, -0.1, 0.1), size / 2)
    lay.place((0.0, 0.0, _u(rng, -15, 15)), (length, 0.0))
    return lay


def offset(rng: np.random.Generator) -> Layout:
    """A corridor 2.2-3.5 m wide with the goal 0.3-0.9 m off its centre line, 3-12 m away
    (a third of them 3-6 m)."""
    w = _u(rng, 2.2, 3.5)
    near = rng.random() < 1 / 3
    dist = _u(rng, 3.0, 6.0) if near else _u(rng, 6.0, 12.0)
    off = _u(rng, 0.3, min(0.9, w / 2 - 0.5)) * (1 if rng.random() < 0.5 else -1)
    lay = Layout(notes=f"corridor {w:.2f} m wide, goal {dist:.1f} m ahead, {off:+.2f} m off")
    lay.rect(-1.0, -w / 2, dist + 1.5, w / 2)
    lay.place((0.0, _u(rng, -0.2, 0.2), _u(rng, -10, 10)), (dist, off))
    return lay


def room(rng: np.random.Generator) -> Layout:
    """An open room 8-14 m x 6-10 m, 3-8 scattered obstacles, start heading anywhere (also
    facing away from the goal)."""
    lx, ly = _u(rng, 8.0, 14.0), _u(rng, 6.0, 10.0)
    lay = Layout(notes=f"room {lx:.1f} x {ly:.1f} m")
    lay.rect(0.0, 0.0, lx, ly)
    sx, sy = _u(rng, 1.0, 2.5), _u(rng, 1.0, ly - 1.0)
    gx, gy = _u(rng, lx - 2.5, lx - 1.0), _u(rng, 1.0, ly - 1.0)
    for _ in range(int(rng.integers(3, 9))):
        x, y = _u(rng, 2.5, lx - 2.5), _u(rng, 0.8, ly - 0.8)
        if rng.random() < 0.5:
            lay.box(x, y, _u(rng, 0.3, 1.0), _u(rng, 0.3, 1.0), _u(rng, 0, 180))
        else:
            lay.circle(x, y, _u(rng, 0.15, 0.45))
    lay.place((sx, sy, _u(rng, -180, 180)), (gx, gy))
    return lay


def turn(rng: np.random.Generator) -> Layout:
    """An L-turn or a T-junction (corridors 2.2-3.5 m wide), the goal round the corner."""
    w = _u(rng, 2.2, 3.5)
    a, b = _u(rng, 5.0, 10.0), _u(rng, 4.0, 8.0)  # leg along x, leg along +y
    h = w / 2
    tee = rng.random() < 0.5
    lay = Layout(notes=f"{'T-junction' if tee else 'L-turn'}, {w:.2f} m wide, legs {a:.1f} and "
                 f"{b:.1f} m")
    lay.wall(-1.0, -h, -1.0, h)  # back end
    lay.wall(-1.0, h, a - h, h)  # inner wall of the first leg
    lay.wall(a - h, h, a - h, h + b)  # inner wall of the second leg
    lay.wall(a - h, h + b, a + h, h + b)  # far end of the second leg
    if tee:
        c = _u(rng, 3.0, 6.0)  # the T's other arm, a dead end to the -y side
        lay.wall(-1.0, -h, a - h, -h)
        lay.wall(a - h, -h, a - h, -h - c)
        lay.wall(a - h, -h - c, a + h, -h - c)
        lay.wall(a + h, -h - c, a + h, h + b)
        lay.bounds = (_r(-1.5), _r(-h - c - 0.5), _r(a + h + 0.5), _r(h + b + 0.5))
    else:
        lay.wall(-1.0, -h, a + h, -h)
        lay.wall(a + h, -h, a + h, h + b)
        lay.bounds = (_r(-1.5), _r(-h - 0.5), _r(a + h + 0.5), _r(h + b + 0.5))
    lay.place((0.0, 0.0, _u(rng, -10, 10)), (a + _u(rng, -0.3, 0.3), h + b - 1.0))
    return lay


def door(rng: np.random.Generator) -> Layout:
    """Two rooms (5-8 m deep each, 5-9 m wide) joined by a 0.9-1.4 m doorway in the wall
    between them."""
    d1, d2, wy = _u(rng, 5.0, 8.0), _u(rng, 5.0, 8.0), _u(rng, 5.0, 9.0)
    dw = _u(rng, 0.9, 1.4)
    dy = _u(rng, 1.0 + dw / 2, wy - 1.0 - dw / 2)
    lay = Layout(notes=f"rooms {d1:.1f} and {d2:.1f} m deep, {wy:.1f} m wide, doorway "
                 f"{dw:.2f} m at y = {dy:.1f} m")
    lay.rect(0.0, 0.0, d1 + d2, wy)
    lay.wall(d1, 0.0, d1, dy - dw / 2)
    lay.wall(d1, dy + dw / 2, d1, wy)
    lay.place((_u(rng, 1.0, d1 - 2.0), _u(rng, 1.0, wy - 1.0), _u(rng, -60, 60)),
              (d1 + _u(rng, 2.0, d2 - 1.0), _u(rng, 1.0, wy - 1.0)))
    return lay


def trap(rng: np.random.Generator) -> Layout:
    """An arena with a trap between start and goal: a U-shape opening towards the start, a
    dead-end pocket beside the straight line, a flat wall or a V wall pointing at the start."""
    lx, ly = _u(rng, 12.0, 16.0), _u(rng, 8.0, 12.0)
    kind = ("u", "pocket", "flat", "v")[int(rng.integers(0, 4))]
    lay = Layout(notes=f"{kind} trap in a {lx:.1f} x {ly:.1f} m arena")
    lay.rect(0.0, 0.0, lx, ly)
    cy = ly / 2
    sx, gx = 1.5, lx - 1.5
    mx = _u(rng, 0.45, 0.55) * lx  # the trap's x
    half = _u(rng, 1.2, 2.2)  # half its width (m)
    if kind == "u":
        depth = _u(rng, 1.2, 2.5)
        lay.wall(mx, cy - half, mx, cy + half)  # bottom of the U, facing the start
        lay.wall(mx, cy - half, mx - depth, cy - half)
        lay.wall(mx, cy + half, mx - depth, cy + half)
    elif kind == "pocket":
        depth = _u(rng, 1.5, 2.5)
        side = 1 if rng.random() < 0.5 else -1
        y0 = cy + side * 0.2  # a pocket just off the straight line, open to the start
        lay.wall(mx, y0, mx, y0 + side * 2 * half)
        lay.wall(mx, y0, mx - depth, y0)
        lay.wall(mx, y0 + side * 2 * half, mx - depth, y0 + side * 2 * half)
        lay.wall(mx, y0 - side * 0.2, mx, y0 - side * (0.2 + _u(rng, 0.3, 1.0)))
    elif kind == "flat":
        lay.wall(mx, cy - half, mx, cy + half)
    else:
        depth = _u(rng, 0.8, 1.8)  # the V's point towards the goal, arms open to the start
        lay.wall(mx, cy, mx - depth, cy - half)
        lay.wall(mx, cy, mx - depth, cy + half)
    lay.place((sx, cy + _u(rng, -0.3, 0.3), _u(rng, -20, 20)), (gx, cy + _u(rng, -1.0, 1.0)))
    return lay


def textured(rng: np.random.Generator) -> Layout:
    """A straight corridor 2.2-3.2 m wide, 12-16 m long, its walls textured (seeded, cells
    0.08-0.2 m) for the camera, no obstacles; the robot starts 0.3-0.6 m off the centre line
    (either side), heading up to 10 deg off the axis, the goal on the centre line at the far
    end: how fast and how well a controller centres the robot (docs/flow.md)."""
    w, length = _u(rng, 2.2, 3.2), _u(rng, 12.0, 16.0)
    off = _u(rng, 0.3, 0.6) * (1 if rng.random() < 0.5 else -1)
    lay = Layout(notes=f"textured corridor {w:.2f} m wide, {length:.1f} m long, start "
                 f"{off:+.2f} m off centre")
    lay.rect(-1.0, -w / 2, length + 1.0, w / 2)
    lay.texture = (int(rng.integers(0, 2**31 - 1)), _r(_u(rng, 0.08, 0.2)))
    lay.place((0.0, off, _u(rng, -10, 10)), (length, 0.0))
    return lay


def paper(rng: np.random.Generator) -> Layout:
    """The seed paper's layout (the built-in world ``paper``), each obstacle moved up to
    0.3 m, the goal up to 0.5 m."""
    def j(s: float) -> float:
        return _u(rng, -s, s)

    lay = Layout(notes="the paper layout with jitter")
    for seg in ((-1, -1.5, 17, -1.5), (-1, 1.5, 8, 1.5), (-1, -1.5, -1, 1.5), (8, 1.5, 8, 7),
                (8, 7, 17, 7), (17, 7, 17, -1.5)):
        lay.wall(*seg)
    lay.box(3.5 + j(0.3), 0.45 + j(0.2), 0.6, 0.6, j(20))
    lay.box(6.0 + j(0.3), -0.7 + j(0.2), 0.6, 0.6, j(20))
    lay.box(11.0 + j(0.3), 1.2 + j(0.3), 0.8, 0.4, 30 + j(20))
    lay.circle(10.0 + j(0.3), 3.0 + j(0.3), 0.3)
    lay.circle(12.5 + j(0.3), 3.5 + j(0.3), 0.35)
    lay.circle(13.5 + j(0.3), 5.8 + j(0.2), 0.25)
    lay.bounds = (-1.5, -2.0, 17.5, 7.5)
    lay.place((0.0, 0.0, 0.0), (15.0 + j(0.5), 5.0 + j(0.5)))
    return lay


FAMILIES: dict[str, Callable[[np.random.Generator], Layout]] = {
    "corridor": corridor,
    "offset": offset,
    "room": room,
    "turn": turn,
    "door": door,
    "trap": trap,
    "paper": paper,
    "textured": textured,
}
"""Family name -> generator, in the order docs/worlds.md describes them."""
