"""Benchmark: Monte Carlo localisation cost per update on a 30 x 30 m map with 16 sonars.

The map is ``tests/data/maps/dense.map`` (a 30 x 30 m hall, ~9000 points). The robot moves
0.05 m and 0.02 rad per cycle along a line through the hall; the mock's sonar gives all 16
ranges at the true pose; every cycle is a full update (motion, sonar weighting, resampling
when the effective sample size falls below half: ``update_min_m`` = 0 forces the sonar step
each time, the worst case). Prints the field build time and ms per update (p50, p99) for a few
particle counts. Goal (docs/localisation.md): p99 < 20 ms at the default 500 particles.

    python bench/mcl.py [--cycles 300]
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from _machine import machine_info  # noqa: E402

from firmware_mock.aria_map import load_map, map_world  # noqa: E402
from firmware_mock.sonar import SonarRing  # noqa: E402
from navfusion.localise import LikelihoodField, MclConfig, MonteCarloLocaliser  # noqa: E402
from p2dx.params import model_params  # noqa: E402

DENSE = ROOT / "tests" / "data" / "maps" / "dense.map"


def run(fld, world, particles: int, cycles: int) -> tuple[float, float, float, float]:
    """(p50, p99) ms per update of wall time, then of this thread's CPU time (the machine
    may be shared: wall time then includes waiting for a core)."""
    poses = model_params("p2dx").sonar_poses
    ring = SonarRing(poses)
    every = tuple(range(16))
    x0, y0 = 3.0, 3.0
    mcl = MonteCarloLocaliser(fld, poses, (x0, y0, math.pi / 4), seed=0,
                              config=MclConfig(particles=particles, update_min_m=0.0,
                                               update_min_rad=0.0))
    times, cpu = [], []
    for k in range(cycles):
        x, y, th = x0 + 0.05 * k * math.cos(math.pi / 4), y0 + 0.05 * k * math.sin(math.pi / 4), \
            math.pi / 4 + 0.02 * math.sin(0.1 * k)
        r = ring.ranges(world, [(every, x, y, th)])
        t, tc = time.perf_counter(), time.thread_time()
        # odometry frame: the start at the origin heading along x
        mcl.update((0.05 * k, 0.0, th - math.pi / 4), r)
        cpu.append(1000.0 * (time.thread_time() - tc))
        times.append(1000.0 * (time.perf_counter() - t))
    a, b = np.array(times), np.array(cpu)
    return (float(np.percentile(a, 50)), float(np.percentile(a, 99)),
            float(np.percentile(b, 50)), float(np.percentile(b, 99)))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cycles", type=int, default=300,
                    help="updates timed per particle count (default 300)")
    args = ap.parse_args()
    print(machine_info())
    world = map_world(load_map(DENSE))
    t = time.perf_counter()
    fld = LikelihoodField.build(world.segments, world.circles)
    print(f"map {DENSE.name}: {len(world.segments)} segments, {len(world.circles)} discs; "
          f"field {fld.dist.shape[1]} x {fld.dist.shape[0]} cells at {fld.res_m} m "
          f"built in {1000 * (time.perf_counter() - t):.0f} ms")
    for n in (250, 500, 1000, 2000):
        p50, p99, c50, c99 = run(fld, world, n, args.cycles)
        print(f"{n:5d} particles, 16 sonars: wall {p50:6.2f} ms p50, {p99:6.2f} ms p99; "
              f"cpu {c50:6.2f} ms p50, {c99:6.2f} ms p99 per update ({args.cycles} updates)")
    print(f"load average {' '.join(f'{v:.1f}' for v in os.getloadavg())}")


if __name__ == "__main__":
    main()
