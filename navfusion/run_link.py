"""The link stages of a run: the link error counters watched once per period, and the pose
carried across a reconnect (:mod:`navfusion.continuity`).

The runner decides what to do (log, abort); these only keep the state and do the arithmetic.
Units: m, rad, s.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from navfusion.continuity import gap_motion_s, gap_uncertainty, position_bound_at, reanchor
from p2dx.state import RobotState

LINK_CHECK_S = 1.0
"""How often (s) the runner reads the link counters; new checksum errors, garbage bytes or
unexpected packets or missed SIPs since the last look give one ``link_errors`` event
(corruption, a short stall, an echo or a babbling device is then named in the log, at most once
per period)."""

LINK_COUNTERS = (("checksum_errors", "corrupted packets"), ("garbage_bytes", "garbage bytes"),
                 ("other_packets", "unexpected packets"), ("sips_missed", "SIPs missed"))


def link_errors(before: dict[str, float], now: dict[str, float]) -> str | None:
    """A sentence naming what the link counters (``LinkStats.as_dict()``) gained between two
    looks, or None if nothing did."""
    parts = [f"{int(now.get(k, 0) - before.get(k, 0))} {what}" for k, what in LINK_COUNTERS
             if now.get(k, 0) > before.get(k, 0)]
    return ", ".join(parts) if parts else None


class LinkWatch:
    """The link counters of ``robot.stats()`` looked at every :data:`LINK_CHECK_S` of run
    time; :meth:`check` gives the ``link_errors`` event's detail and fields when they grew."""

    def __init__(self, robot: Any) -> None:
        self._stats: Callable[[], Any] | None = getattr(robot, "stats", None)
        self._seen: dict[str, float] = _counters(self._stats()) if self._stats else {}
        self._next = LINK_CHECK_S

    def check(self, t: float) -> tuple[str, dict[str, float]] | None:
        """At run time ``t`` (s): (detail, counters) if the counters grew since the last look
        a period ago, else None."""
        if self._stats is None or t < self._next:
            return None
        self._next = t + LINK_CHECK_S
        counters = _counters(self._stats())
        what = link_errors(self._seen, counters)
        self._seen = counters
        if what is None:
            return None
        return (f"{what} since t = {max(0.0, t - LINK_CHECK_S):.1f} s",
                {k: counters[k] for k, _ in LINK_COUNTERS})


def _counters(stats: Any) -> dict[str, float]:
    """The :data:`LINK_COUNTERS` of a ``LinkStats`` snapshot, read as attributes: its
    ``as_dict`` (``dataclasses.asdict``, ~20 fields copied recursively) costs more than the
    four values this watch compares and logs."""
    return {k: getattr(stats, k) for k, _ in LINK_COUNTERS}


@dataclass
class Reanchored:
    """One re-anchoring: the new odometry origin (x0 m, y0 m, th0 rad, world frame), the
    accumulated bounds (m, rad), that bound carried to the goal (m) and the event's fields."""

    origin: tuple[float, float, float]
    uncertainty_m: float
    heading_uncertainty_rad: float
    at_goal_m: float
    detail: str
    fields: dict[str, Any]


class Continuity:
    """The pose across reconnects: the last world pose and command seen, the accumulated bound
    on the motion nobody saw (m, rad)."""

    def __init__(self) -> None:
        self.last_world: RobotState | None = None
        self.last_cmd = (0.0, 0.0)
        self.due = False
        self.pose_unc_m = 0.0
        self.heading_unc_rad = 0.0

    def reconnected(self) -> None:
        """The link came back: the next SIP restarts odometry and must be re-anchored."""
        self.due = self.last_world is not None

    def reanchor(self, robot: Any, mission: Any, raw: RobotState) -> Reanchored | None:
        """The origin that puts ``raw`` (the first SIP after a reconnect) at the last pose
        seen, with the bound grown by the gap's motion; None when no re-anchor is due."""
        last = self.last_world
        if not self.due or last is None:
            return None
        self.due = False
        origin = reanchor((last.x, last.y, last.theta), (raw.x, raw.y, raw.theta))
        motion = gap_motion_s(getattr(robot, "deadman_s", 0.5),
                              getattr(robot, "link_timeout_s", 2.0),
                              getattr(robot, "watchdog_s", 2.0),
                              getattr(robot, "sip_cycle_s", 0.1))
        lim = mission.fusion.limits
        dp, dh = gap_uncertainty(max(abs(last.v), abs(self.last_cmd[0])),
                                 max(abs(last.omega), abs(self.last_cmd[1])),
                                 motion, lim.safety_decel_m_s2, lim.safety_rot_decel_rad_s2)
        self.pose_unc_m += dp
        self.heading_unc_rad += dh
        g = mission.waypoints[-1]
        ahead = math.hypot(g.x - last.x, g.y - last.y)
        at_goal = position_bound_at(self.pose_unc_m, self.heading_unc_rad, ahead)
        detail = (f"odometry restarted at the reconnect: continuing from the last pose "
                  f"seen, uncertain by up to {self.pose_unc_m:.2f} m and "
                  f"{math.degrees(self.heading_unc_rad):.0f} deg")
        fields = {"pose": [last.x, last.y, last.theta], "odometry": [raw.x, raw.y, raw.theta],
                  "uncertainty_m": self.pose_unc_m,
                  "heading_uncertainty_rad": self.heading_unc_rad, "at_goal_m": at_goal}
        return Reanchored(origin, self.pose_unc_m, self.heading_unc_rad, at_goal, detail, fields)
