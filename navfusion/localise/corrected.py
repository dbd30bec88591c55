"""The localised pose as the loop sees it: a :class:`~p2dx.state.RobotState` whose odometry
pose is replaced by the filter's estimate (docs/localisation.md, "In the loop").

The loop, its controllers and its goal test work in the odometry frame (the origin where the
robot started); a mission's map goals are turned into that frame from the start pose. So the
estimate (map frame) is put back into the same frame: ``corrected = start^-1 * estimate``.
With perfect odometry and a perfect filter the corrected state equals the odometry state;
with drift it is what the odometry would have read without it. Only the SIP's new sonar
readings (``state.sonar_new``) are given to the filter, the others are stale (NaN).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from navfusion.localise.mcl import Estimate, MonteCarloLocaliser
from p2dx.state import RobotState


class CorrectedOdometry:
    """Feed the filter one SIP at a time; hand out the state with the localised pose.

    Args:
        mcl: the filter (its particles in the map frame).
        start: the map pose (x, y m, theta rad) of the odometry origin (the start pose).
    """

    def __init__(self, mcl: MonteCarloLocaliser, start: Sequence[float]) -> None:
        self.mcl = mcl
        self.start = (float(start[0]), float(start[1]), float(start[2]))
        self.estimate: Estimate | None = None
        """The last estimate (map frame, with its covariance), for the telemetry."""

    def correct(self, state: RobotState) -> RobotState:
        """``state`` with x, y (m), theta (rad) from the filter, in the odometry frame."""
        n = len(self.mcl.mounts.x)
        ranges = np.full(n, np.nan)
        for i in state.sonar_new:
            r = state.sonar_range[i] if i < len(state.sonar_range) else None
            if i < n and r is not None:
                ranges[i] = r
        e = self.mcl.update((state.x, state.y, state.theta), ranges)
        self.estimate = e
        sx, sy, sth = self.start
        c, s = math.cos(sth), math.sin(sth)
        dx, dy = e.x - sx, e.y - sy
        return replace(state, x=c * dx + s * dy, y=-s * dx + c * dy,
                       theta=math.remainder(e.theta - sth, math.tau))
