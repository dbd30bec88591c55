"""The map as the mock's world and back: solid segments and point discs (m) from a map, a log
header's map record, and a map of a YAML world that MobileSim opens."""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from firmware_mock.aria_map.model import AriaMap, MapObject

if TYPE_CHECKING:
    from firmware_mock.world import World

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
