"""Write the project's own ARIA maps (drawn here, in code, so they can be regenerated).

    python tests/data/maps/make_maps.py     # writes firmware_mock/data/maps/office.map
                                            # and tests/data/maps/dense.map

``office``: a 24 x 14 m floor, a 2 m corridor along x, four rooms south and three north, each
behind a 1.2 m door; a lab with a second door closed by a ForbiddenLine; a ForbiddenArea in
the kitchen; two tables as Sim.BoxObstacle; a cabinet as a point cluster; every wall also
sampled as DATA points every 100 mm (as a laser scan would give them). RobotHome in the
corridor, a Dock, seven named goals.

``dense``: a 30 x 30 m hall with ~12 000 DATA points (walls and pillars as point clouds, a
few lines), for the speed of the mock and the planner on a big cloud.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[3]
sys.path.insert(0, str(ROOT))

from firmware_mock.aria_map import AriaMap, MapObject, write_map  # noqa: E402

DOOR = 1200.0  # mm


def _wall_with_doors(x1, y1, x2, y2, doors):
    """Segments (mm) of an axis-parallel wall with door gaps centred at ``doors`` (mm along
    the wall's varying coordinate)."""
    horizontal = y1 == y2
    a, b = (x1, x2) if horizontal else (y1, y2)
    cuts = sorted((d - DOOR / 2, d + DOOR / 2) for d in doors)
    out, cur = [], a
    for lo, hi in cuts:
        out.append((cur, lo))
        cur = hi
    out.append((cur, b))
    return [(s, y1, e, y1) if horizontal else (x1, s, x1, e) for s, e in out if e > s]


def _sample(segs, step=100.0):
    pts = []
    for x1, y1, x2, y2 in segs:
        n = max(1, int(math.hypot(x2 - x1, y2 - y1) // step))
        for k in range(n + 1):
            pts.append((x1 + (x2 - x1) * k / n, y1 + (y2 - y1) * k / n))
    return pts


def office() -> AriaMap:
    W, H = 24000.0, 14000.0
    c0, c1 = 6000.0, 8000.0  # corridor walls
    segs = [(0, 0, W, 0), (W, 0, W, H), (W, H, 0, H), (0, H, 0, 0)]
    # south rooms: room1 0-6, room2 6-12, room3 12-18, lab 18-24 (doors into the corridor)
    segs += _wall_with_doors(0, c0, W, c0, [3000, 9000, 15000, 19500, 22500])
    segs += [(6000, 0, 6000, c0), (12000, 0, 12000, c0), (18000, 0, 18000, c0)]
    # north rooms: office4 0-8, kitchen 8-14, meeting 14-24
    segs += _wall_with_doors(0, c1, W, c1, [4000, 11000, 19000])
    segs += [(8000, c1, 8000, H), (14000, c1, 14000, H)]
    # a cabinet in room3 (points only: only the cloud knows it)
    cab = [(x, y) for x in np.arange(16800.0, 17501.0, 100.0)
           for y in np.arange(300.0, 1001.0, 100.0)]
    pts = _sample(segs) + cab
    objs = [
        MapObject("RobotHome", 2000, 7000, 0.0, name="home"),
        MapObject("Dock", 23000, 7000, 180.0, name="dock"),
        MapObject("Goal", 3000, 3000, 0.0, name="room1"),
        MapObject("Goal", 9000, 2500, 0.0, name="room2"),
        MapObject("Goal", 15000, 3000, 0.0, name="room3"),
        MapObject("GoalWithHeading", 22500, 2500, -90.0, name="lab"),
        MapObject("Goal", 4000, 11000, 0.0, name="office4"),
        MapObject("Goal", 11000, 11500, 0.0, name="kitchen"),
        MapObject("GoalWithHeading", 19000, 11000, 90.0, name="meeting"),
        # the lab's east door (x = 22.5 m) is closed to navigation
        MapObject("ForbiddenLine", 0, 0, 0.0, from_to=(21900, 6000, 23100, 6000)),
        # the kitchen counter corner: no driving there
        MapObject("ForbiddenArea", 0, 0, 0.0, name="counter",
                  from_to=(12500, 12500, 14000, 14000)),
        # tables: a box in room2 and one in the meeting room
        MapObject("Sim.BoxObstacle", 10500, 4500, 0.0, name="table2",
                  from_to=(10000, 4000, 11000, 5000)),
        MapObject("Sim.BoxObstacle", 0, 0, 0.0, name="table_meeting",
                  from_to=(16000, 10500, 17500, 11500)),
    ]
    info = [
        ("SectorType", "Name=Sim.BoxObstacle", '"Label=Box Obstacle"',
         '"Desc=A box obstacle (simulators only)"', '"Sim.Obstacle=yes"'),
        ("GoalType", "Name=Goal", '"Label=Goal"'),
        ("GoalType", "Name=GoalWithHeading", '"Label=Goal with heading"', "Heading=Required"),
        ("DockType", "Name=Dock", '"Label=Dock"'),
    ]
    return AriaMap("2D-Map", 100.0, [("Display", '"navfusion office"')], info, objs,
                   np.array(segs, float), np.array(pts, float), "office.map")


def dense() -> AriaMap:
    S = 30000.0
    segs = [(0, 0, S, 0), (S, 0, S, S), (S, S, 0, S), (0, S, 0, 0)]
    walls = segs + [(10000, 0, 10000, 18000), (20000, 12000, 20000, S)]
    pts = _sample(walls, 20.0)
    rng = np.random.default_rng(3)
    for cx, cy in rng.uniform(3000, 27000, size=(20, 2)):
        pts += [(cx + 250 * math.cos(a), cy + 250 * math.sin(a))
                for a in np.linspace(0, 2 * math.pi, 60, endpoint=False)]
    objs = [MapObject("RobotHome", 2000, 2000, 0.0, name="home"),
            MapObject("Goal", 27000, 27000, 0.0, name="far")]
    return AriaMap("2D-Map", 20.0, [], [], objs, np.array(segs, float),
                   np.rint(np.array(pts, float)), "dense.map")


def main() -> None:
    write_map(office(), ROOT / "firmware_mock" / "data" / "maps" / "office.map")
    write_map(dense(), ROOT / "tests" / "data" / "maps" / "dense.map")


if __name__ == "__main__":
    main()
