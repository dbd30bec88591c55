"""The localisation stage of a run: Monte Carlo localisation on the mission's map in the loop
(docs/localisation.md, "In the loop").

With ``localise: mcl`` (the default when the mission names a ``map:``) the runner hands every
SIP's odometry pose, already in the world frame (start pose composed with odometry, so it is
continuous across a reconnect), to :meth:`Localisation.locate`; the filter
(:class:`~navfusion.localise.MonteCarloLocaliser`, seeded by the mission's seed) takes the
odometry step and the SIP's new sonar readings and returns the state with the estimate
(x, y m, theta rad, map frame = world frame): the belief. The planner's route and the waypoint
test use the belief; the fused loop keeps running on the odometry pose (its sonar memory and
the safety filter's remembered echoes need a pose that never jumps, as ROS keeps its local
costmap in ``odom``), and its goal is the route's carrot carried into the odometry frame by the
current correction (:meth:`Localisation.to_odom`, a rigid motion: a distance to the goal there
is the belief's distance to it in the map). So the goal controller and the loop's goal test
act on the localised pose. :meth:`Localisation.fields` gives the cycle record's ``odom_pose``,
``pose_cov`` and ``pose_lost``; the record's ``pose`` and ``goal`` are put in the map frame.

The filter starts as a cloud about the mission's start pose (the map's home, ``start:`` or
``--pose``), :data:`START_SIGMA` wide: the start is a belief, and the filter recovers from a
wrong one of about 1 m and 30 deg within a few metres of travel (docs/localisation.md).
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import numpy as np

from navfusion.localise import LikelihoodField, MclConfig, MonteCarloLocaliser, MotionNoise
from navfusion.localise.mcl import Estimate
from navfusion.mission import Mission
from p2dx.state import RobotState

GOAL_SIGMAS = 2.0
"""How many position stds (m) of the estimate the goal test keeps inside the tolerance."""

START_SIGMA = (0.2, 0.1)
"""Std of the initial cloud about the start pose (m, rad): a robot put down by hand."""


def map_field(map_file: str) -> LikelihoodField:
    """The likelihood field of an ARIA map: its lines, box edges and point discs that a sonar
    hears (the low ones, which it does not, are left out)."""
    from firmware_mock.aria_map import load_map, map_world

    w = map_world(load_map(map_file))
    return LikelihoodField.build(w.segments[~w.low_segments], w.circles[~w.low_circles])


class Localisation:
    """The loop's localiser for one run.

    Args:
        mission: the mission (its ``map``, ``seed`` and start pose).
        params: the robot's model parameters (its sonar poses).
        config: the filter's settings (default :class:`~navfusion.localise.MclConfig`).
    """

    def __init__(self, mission: Mission, params: Any, config: MclConfig | None = None) -> None:
        assert mission.map is not None
        s = mission.start
        self.mcl = MonteCarloLocaliser(map_field(mission.map), params.sonar_poses,
                                       (s.x, s.y, s.theta), START_SIGMA, motion=MotionNoise(),
                                       config=config, seed=mission.seed)
        self.estimate: Estimate | None = None
        self._odom: RobotState | None = None

    def header(self) -> dict[str, Any]:
        """The log header's ``localise`` field."""
        c = self.mcl.config
        return {"method": "mcl", "particles": c.particles, "kld": c.kld,
                "start_sigma": list(START_SIGMA),
                "frame": "pose: the MCL estimate (map frame); odom_pose: start pose composed "
                         "with odometry"}

    def locate(self, odom: RobotState) -> RobotState:
        """``odom`` (world-frame odometry pose, m and rad) with x, y, theta replaced by the
        filter's estimate after this SIP."""
        n = len(self.mcl.mounts.x)
        ranges = np.full(n, np.nan)
        for i in odom.sonar_new:
            r = odom.sonar_range[i] if i < len(odom.sonar_range) else None
            if i < n and r is not None:
                ranges[i] = r
        e = self.mcl.update((odom.x, odom.y, odom.theta), ranges)
        self.estimate, self._odom = e, odom
        return replace(odom, x=e.x, y=e.y, theta=e.theta)

    def to_odom(self, x: float, y: float) -> tuple[float, float]:
        """A map-frame point (m) in the loop's odometry frame, by the current correction."""
        e, o = self.estimate, self._odom
        if e is None or o is None:
            return x, y
        c, s = math.cos(e.theta), math.sin(e.theta)
        rx, ry = c * (x - e.x) + s * (y - e.y), -s * (x - e.x) + c * (y - e.y)
        c, s = math.cos(o.theta), math.sin(o.theta)
        return o.x + c * rx - s * ry, o.y + s * rx + c * ry

    def to_map(self, pts: np.ndarray) -> np.ndarray:
        """(N, 2) odometry-frame points (m) in the map frame, by the current correction."""
        e, o = self.estimate, self._odom
        if e is None or o is None or not len(pts):
            return pts
        c, s = math.cos(o.theta), math.sin(o.theta)
        d = np.asarray(pts, float) - (o.x, o.y)
        rel = np.column_stack((c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]))
        c, s = math.cos(e.theta), math.sin(e.theta)
        return np.column_stack((e.x + c * rel[:, 0] - s * rel[:, 1],
                                e.y + s * rel[:, 0] + c * rel[:, 1]))

    def tolerance(self, tolerance_m: float) -> float:
        """The goal test's radius (m) on the estimate for a goal of ``tolerance_m`` (m): less
        twice the estimate's position std (its covariance's larger axis), at most half of it,
        so that a goal claimed on the estimate is within its tolerance in the true frame."""
        e = self.estimate
        if e is None or tolerance_m <= 0.0:
            return tolerance_m
        sd = math.sqrt(max(0.0, float(np.linalg.eigvalsh(e.cov[:2, :2])[-1])))
        return tolerance_m - min(GOAL_SIGMAS * sd, 0.5 * tolerance_m)

    def fields(self) -> dict[str, Any]:
        """The cycle record's fields: ``odom_pose`` [x, y, theta] (m, rad), ``pose_cov`` the
        estimate's 3 x 3 covariance (m², m·rad, rad²) as nested lists, ``pose_lost`` (bool)."""
        e, o = self.estimate, self._odom
        if e is None or o is None:
            return {}
        return {"odom_pose": [o.x, o.y, o.theta],
                "pose_cov": [[float(v) for v in row] for row in e.cov],
                "pose_lost": bool(e.lost)}
