"""Builds the per-cycle :class:`~navfusion.context.LawContext` (docs/fusion.md §4.1).

One :class:`ContextTracker` per loop; :meth:`ContextTracker.update` is called once per cycle
with the state, the observation bundle and the current goal. It keeps the little memory the
context needs (the goal-distance history for ``progress_m_s``, the corridor confidence's
average) and forgets it on :meth:`reset` and, for progress, on a goal change.

The corridor part runs the corridor controller's estimator
(:func:`navfusion.controllers.corridor.observed_corridor`) with its default gates: the context
describes the corridor as the default controller would see it, whatever gains a mission gives
the controller itself (with the default gains the two share one estimate per cycle).
"""

from __future__ import annotations

import math
from collections import deque

from navfusion.context import LawContext
from navfusion.controllers.corridor import GAINS as CORRIDOR_GAINS
from navfusion.controllers.corridor import GATES, CorridorGeometry, observed_corridor
from navfusion.observations import Observations
from navfusion.sonar import SonarRing
from navfusion.spec import resolved
from p2dx.conventions import wrap_angle
from p2dx.state import RobotState

PROGRESS_WINDOW_S = 5.0
"""Window (s) over which ``progress_m_s`` is the goal distance's rate of decrease."""

CORRIDOR_TAU_S = 1.0
"""Time constant (s) of the corridor confidence's exponential average."""

LINE_TAU_S = 2.0
"""Time constant (s) of the centre line's average in the odometry frame (its direction and
lateral position): one estimate's heading error (~0.06 rad with 1 cm sonar noise) times a goal
distance of several metres would otherwise swamp the goal's offset."""

LINE_GAP_S = 2.0
"""Without a corridor estimate for this long (s) the centre line is forgotten."""

SIDE_MIN_RAD = math.radians(35.0)
SIDE_MAX_RAD = math.radians(100.0)
"""A transducer forward of the axle whose heading's magnitude lies in [35, 100] deg belongs to
a side sector."""


def sectors(ring: SonarRing) -> tuple[tuple[int, ...], tuple[int, ...], tuple[int, ...]]:
    """(front, left, right) transducer numbers: the limiter's forward cone, then those forward
    of the axle looking 35..100 deg to the left and to the right (on a Pioneer ring: (2..5),
    (0, 1), (6, 7))."""
    front = tuple(ring.limit_front)
    fwd = [(i, m.heading_rad) for i, m in enumerate(ring.mounts) if m.x_m > 0.0 and i not in front]
    left = tuple(i for i, h in fwd if SIDE_MIN_RAD <= h <= SIDE_MAX_RAD)
    right = tuple(i for i, h in fwd if -SIDE_MAX_RAD <= h <= -SIDE_MIN_RAD)
    return front, left, right


def _nearest(ranges: tuple[float | None, ...], idx: tuple[int, ...]) -> float:
    best = math.inf
    n = len(ranges)
    for i in idx:
        r = ranges[i] if i < n else None
        if r is not None and r < best:
            best = r
    return best


class ContextTracker:
    """The context's memory and its per-cycle computation for one robot ring."""

    def __init__(self, ring: SonarRing) -> None:
        self.front, self.left, self.right = sectors(ring)
        self.sides = ring.side_pairs
        self.geom = CorridorGeometry.from_ring(ring) if ring.side_pairs is not None else None
        self.g = resolved(CORRIDOR_GAINS, {})
        self.gates = tuple(self.g[k] for k in GATES)
        self.reset()

    def reset(self) -> None:
        """Forget the progress history and the corridor average."""
        self._hist: deque[tuple[float, float]] = deque()
        self._goal: tuple[float, float] | None = None
        self._corr = 0.0
        self._t_last: float | None = None
        self._line: list[float] | None = None  # cos, sin of the axis direction; lateral offset
        self._t_seen = -math.inf

    def _corridor(self, state: RobotState, obs: Observations) -> tuple[bool, float, float]:
        """(seen, x_t m, th_t rad) of the corridor estimate this cycle."""
        sonar = obs.sonar
        if sonar is None or self.sides is None or self.geom is None:
            return False, 0.0, 0.0
        # the corridor controller asks the same this cycle: computed once (observed_corridor)
        est = observed_corridor(state, sonar, self.sides, self.geom, self.gates)
        if est is None:
            return False, 0.0, 0.0
        return True, est.x_t, est.th_t

    def _goal_offset(self, state: RobotState, goal: tuple[float, float], t: float, dt: float,
                     seen: bool, x_t: float, th_t: float) -> float:
        """The goal's lateral distance from the centre line (m, + left of the axis), the line
        averaged in the odometry frame (:data:`LINE_TAU_S`); nan without a recent corridor."""
        if seen:
            psi = state.theta - th_t  # the axis direction in the odometry frame
            c, s = math.cos(psi), math.sin(psi)
            if self._line is None or t - self._t_seen > LINE_GAP_S:
                self._line = [c, s, 0.0]
                k_line = 1.0
            else:
                k_line = 1.0 - math.exp(-dt / LINE_TAU_S)
                ln = self._line
                if ln[0] * c + ln[1] * s < 0.0:  # the same axis seen facing the other way
                    c, s = -c, -s
                ln[0] += k_line * (c - ln[0])
                ln[1] += k_line * (s - ln[1])
            ln = self._line
            norm = math.hypot(ln[0], ln[1]) or 1.0
            ln[0], ln[1] = ln[0] / norm, ln[1] / norm
            # the centre line's lateral position along the averaged normal n = (-sin, cos):
            # the robot's minus its offset x_t from the line
            lat = -ln[1] * state.x + ln[0] * state.y - x_t
            ln[2] = lat if k_line >= 1.0 else ln[2] + k_line * (lat - ln[2])
            self._t_seen = t
        if self._line is None or t - self._t_seen > LINE_GAP_S:
            return math.nan
        ln = self._line
        return -ln[1] * goal[0] + ln[0] * goal[1] - ln[2]

    def update(
        self, state: RobotState, obs: Observations, goal: tuple[float, float]
    ) -> LawContext:
        """This cycle's context for ``state`` (odometry, m and rad), ``obs`` and ``goal`` (m)."""
        dx, dy = goal[0] - state.x, goal[1] - state.y
        rho = math.hypot(dx, dy)
        alpha = wrap_angle(math.atan2(dy, dx) - state.theta) if rho > 0.0 else 0.0
        t = state.t
        if goal != self._goal:
            self._goal = goal
            self._hist.clear()
        hist = self._hist
        hist.append((t, rho))
        while len(hist) > 1 and t - hist[1][0] >= PROGRESS_WINDOW_S:
            hist.popleft()
        t0, rho0 = hist[0]
        progress = (rho0 - rho) / (t - t0) if t - t0 >= PROGRESS_WINDOW_S else math.nan

        seen, x_t, th_t = self._corridor(state, obs)
        dt = 0.0 if self._t_last is None else max(0.0, t - self._t_last)
        self._t_last = t
        k = 1.0 - math.exp(-dt / CORRIDOR_TAU_S) if dt > 0.0 else 0.0
        self._corr += k * ((1.0 if seen else 0.0) - self._corr)
        offset = self._goal_offset(state, goal, t, dt, seen, x_t, th_t)

        sonar = obs.sonar
        ranges = sonar.fresh if sonar is not None else ()
        return LawContext(
            rho, alpha, _nearest(ranges, self.front), _nearest(ranges, self.left),
            _nearest(ranges, self.right), self._corr, offset, progress,
        )
