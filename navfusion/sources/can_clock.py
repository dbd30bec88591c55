"""Bus time stamps onto the robot clock, and the robot pose at a stamp (pure; s, m, rad).

Time stamps come from the bus (``msg.timestamp``, the adapter's or the kernel's clock). They are
mapped onto the robot clock by the tightest offset seen: a frame polled at robot time t_poll
with bus stamp ts arrived at or before t_poll, so ts - t_poll is a lower bound of the offset,
and the largest such bound is kept. A reading's age is then underestimated by at most the
smallest arrival-to-poll wait seen (at 50 frames/s against 10 SIPs/s: under 20 ms), which
``stale_s`` must cover. A bus that gives no stamps reads as "arrived at the poll".
"""

from __future__ import annotations

import math

from navfusion.observations import Pose2


class BusClock:
    """The bus-to-robot clock offset (s), the tightest lower bound seen since :meth:`reset`."""

    def __init__(self) -> None:
        self.offset: float | None = None

    def reset(self) -> None:
        """Forget the offset (a reopened bus may stamp on another clock)."""
        self.offset = None

    def robot_time(self, stamp: float | None, now: float) -> float:
        """Robot time (s) of a frame with bus stamp ``stamp`` (s; None or 0: no stamp) polled
        at robot time ``now``; never later than ``now``."""
        if not stamp:
            return now
        lower = stamp - now
        if self.offset is None or lower > self.offset:
            self.offset = lower
        return min(now, stamp - self.offset)


def pose_between(prev: tuple[float, Pose2] | None, t: float, now: float, pose: Pose2) -> Pose2:
    """Odometry (x m, y m, theta rad) at time ``t``, interpolated between the last cycle
    ``prev`` = (time s, pose) and this one (``now``, ``pose``); clamped to the two ends."""
    if prev is None or t >= now:
        return pose
    t0, p0 = prev
    if t <= t0 or now <= t0:
        return p0
    a = (t - t0) / (now - t0)
    dth = math.remainder(pose[2] - p0[2], math.tau)
    return (p0[0] + a * (pose[0] - p0[0]), p0[1] + a * (pose[1] - p0[1]), p0[2] + a * dth)
