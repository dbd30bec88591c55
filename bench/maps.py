"""Benchmark: ARIA maps -- parsing, the mock's sonar on a big point cloud, the global planner.

* parse: ``load_map`` of the office (1527 points) and of ``tests/data/maps/dense.map``
  (a 30 x 30 m hall, ~9000 points), best of ``--repeat``;
* sonar: one SIP's worth of the mobilesim profile (all 16 transducers) at poses along a line
  through the map, ms per SIP (p50, p99), the map's point cloud as discs;
* planner: grid build (ms) and one plan from home to every named goal (ms each), the office;
  one long plan on the dense hall.

    python bench/maps.py [--repeat 3]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from _machine import machine_info  # noqa: E402

from firmware_mock.aria_map import load_map, map_world  # noqa: E402
from firmware_mock.sonar import SonarRing  # noqa: E402
from navfusion.planner import GlobalPlanner, geometry_of_map  # noqa: E402
from p2dx.params import model_params  # noqa: E402

DENSE = ROOT / "tests" / "data" / "maps" / "dense.map"


def _best(fn, repeat: int) -> float:
    out = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t)
    return min(out)


def sonar_ms(world, a, b, n=300) -> tuple[float, float]:
    ring = SonarRing(model_params("p2dx").sonar_poses)
    times = []
    for k in range(n):
        u = k / (n - 1)
        x, y = a[0] + u * (b[0] - a[0]), a[1] + u * (b[1] - a[1])
        t = time.perf_counter()
        ring.ranges(world, [(tuple(range(16)), x, y, 0.05 * k)])
        times.append(1000 * (time.perf_counter() - t))
    times.sort()
    return statistics.median(times), times[int(0.99 * (n - 1))]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    print(machine_info())
    office, dense = load_map("office"), load_map(DENSE)
    for name, path, m in (("office", "office", office), ("dense", DENSE, dense)):
        t = _best(lambda p=path: load_map(p), args.repeat)
        print(f"parse {name:7s} {len(m.points):6d} points {len(m.lines):4d} lines: "
              f"{1000 * t:7.1f} ms")
    for name, m, a, b in (("office", office, (2.0, 7.0), (22.0, 7.0)),
                          ("dense", dense, (2.0, 2.0), (28.0, 28.0))):
        p50, p99 = sonar_ms(map_world(m), a, b)
        print(f"sonar {name:7s} 16 sonars per SIP: p50 {p50:6.2f} ms, p99 {p99:6.2f} ms")
    for name, m in (("office", office), ("dense", dense)):
        geom = geometry_of_map(m)
        build = _best(lambda g=geom: GlobalPlanner(g, inflate_m=0.3125), args.repeat)
        pl = GlobalPlanner(geom, inflate_m=0.3125)
        home = m.home_pose()[:2]
        plans = []
        for place in m.places().values():
            if (place.x, place.y) == home:
                continue
            t = time.perf_counter()
            pl.plan(home, (place.x, place.y))
            plans.append(1000 * (time.perf_counter() - t))
        print(f"planner {name:7s} grid {pl.free.shape[1]} x {pl.free.shape[0]}: build "
              f"{1000 * build:6.1f} ms; plan from home: median {statistics.median(plans):6.1f} "
              f"ms, max {max(plans):6.1f} ms ({len(plans)} goals)")


if __name__ == "__main__":
    main()
