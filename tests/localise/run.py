"""A simulated drive on a map for the localisation tests and bench: the mock's physics (with
odometry error) and sonar at the true pose, a waypoint follower on the true pose, the filter
fed the odometry and the ranges once per 100 ms SIP."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from firmware_mock.aria_map import load_map, map_path, map_world
from firmware_mock.physics import Drive, odometry_error
from firmware_mock.sonar import SonarRing
from firmware_mock.world import Pose, World
from navfusion.localise import LikelihoodField, MonteCarloLocaliser, MotionNoise
from p2dx.params import model_params

DRIFT = {"distance_scale": 0.03, "rotation_scale": -0.04, "distance_sigma": 0.02,
         "rotation_sigma": 0.04}
"""The odometry error of the tests: a few percent of distance, worse in heading."""

ROUTE = ((19.5, 7.0), (19.5, 3.0), (22.5, 2.5))
"""Home (2, 7) east along the office corridor, south through the lab's door, east to the lab."""


def office() -> World:
    return map_world(load_map(map_path("office")))


@dataclass
class Trace:
    truth: list[tuple[float, float, float]] = field(default_factory=list)
    odom: list[tuple[float, float, float]] = field(default_factory=list)  # in the map frame
    est: list[tuple[float, float, float]] = field(default_factory=list)
    lost: list[bool] = field(default_factory=list)
    travelled: list[float] = field(default_factory=list)

    @staticmethod
    def _err(a, b) -> tuple[np.ndarray, np.ndarray]:
        a, b = np.array(a), np.array(b)
        pos = np.hypot(a[:, 0] - b[:, 0], a[:, 1] - b[:, 1])
        ang = np.abs(np.remainder(a[:, 2] - b[:, 2] + math.pi, math.tau) - math.pi)
        return pos, ang

    def est_error(self) -> tuple[np.ndarray, np.ndarray]:
        return self._err(self.est, self.truth)

    def odom_error(self) -> tuple[np.ndarray, np.ndarray]:
        return self._err(self.odom, self.truth)


def drive(world: World, mcl: MonteCarloLocaliser | None, *, start=(2.0, 7.0, 0.0),
          route=ROUTE, drift=DRIFT, seed=0, max_cycles=2000, on_cycle=None,
          kidnap=None) -> Trace:
    """Follow ``route`` (m) from ``start`` on the true pose; returns the trace. ``kidnap``
    (cycle, dx m, dy m, dtheta rad): at that cycle the robot is carried by so much, unseen by
    its odometry (the kidnapped robot)."""
    d = Drive(world=world, start=Pose(*start), noise=odometry_error(drift), seed=seed)
    ring = SonarRing(model_params("p2dx").sonar_poses)
    every = tuple(range(ring.count))
    c0, s0 = math.cos(start[2]), math.sin(start[2])
    tr, wp, dist = Trace(), 0, 0.0
    for k in range(max_cycles):
        if wp == len(route):
            break
        if kidnap is not None and k == kidnap[0]:
            d.x, d.y = d.x + kidnap[1], d.y + kidnap[2]
            d.theta = math.remainder(d.theta + kidnap[3], math.tau)
        gx, gy = route[wp]
        dx, dy = gx - d.x, gy - d.y
        if math.hypot(dx, dy) < 0.15:
            wp += 1
            continue
        err = math.remainder(math.atan2(dy, dx) - d.theta, math.tau)
        d.set_rvel(math.degrees(max(-1.0, min(1.0, 2.0 * err))))
        d.set_vel(500.0 * max(0.0, math.cos(err)) ** 4)
        x0, y0 = d.x, d.y
        for _ in range(10):
            d.step(0.01, enabled=True)
        dist += math.hypot(d.x - x0, d.y - y0)
        ox, oy = d.odo_x / 1000.0, d.odo_y / 1000.0
        tr.odom.append((start[0] + c0 * ox - s0 * oy, start[1] + s0 * ox + c0 * oy,
                        math.remainder(start[2] + d.odo_th, math.tau)))
        tr.truth.append((d.x, d.y, d.theta))
        tr.travelled.append(dist)
        if mcl is not None:
            r = ring.ranges(world, [(every, d.x, d.y, d.theta)])
            if on_cycle is not None:
                e = on_cycle(mcl, (ox, oy, d.odo_th), r)
            else:
                e = mcl.update((ox, oy, d.odo_th), r)
            tr.est.append((e.x, e.y, e.theta))
            tr.lost.append(e.lost)
    return tr


def localiser(world: World, start, sigma=(0.1, 0.05), seed=0, **kw) -> MonteCarloLocaliser:
    fld = LikelihoodField.build(world.segments[~world.low_segments],
                                world.circles[~world.low_circles])
    return MonteCarloLocaliser(fld, model_params("p2dx").sonar_poses, start, sigma,
                               motion=MotionNoise.for_error(DRIFT), seed=seed, **kw)
