"""The sonar ring as an observation source: its geometry and roles from the robot model, and
the per-cycle :class:`SonarObservation`.

Geometry comes from the model (``ModelParams.sonar_poses``, i.e. ``models.json``), never from
sonar numbers, so a robot with another ring works. The roles the controllers and the limits
need are derived from the mounting poses (x forward, y left, heading CCW from forward):

* ``front``: the obstacle sonars of the avoid controller (docs/paper.md §4.2) — forward of the axle
  (x > 0) and facing strictly between -90 and +90 deg, ordered left to right (heading
  descending). On a Pioneer ring: 1..6.
* ``limit_front``: the forward transducers within :data:`LIMIT_HALF_ANGLE_RAD` (35 deg) of
  straight ahead, the hard limiter's (on a Pioneer ring: 2..5).
* ``side_pairs``: the side-looking transducers (heading +-90 deg) foremost and rearmost on each
  side, for corridor centering: (left front, left rear, right front, right rear); on a
  Pioneer ring (0, 15, 7, 8). None if a side has fewer than two.

The robot pose at capture of each transducer's reading is the odometry pose of the SIP that
brought it (``state.sonar_new``): the firmware reports no finer time than the SIP cycle.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass
from typing import NamedTuple

from navfusion.observations import Pose2
from p2dx.conventions import SONAR_MAX_RANGE_M
from p2dx.params import ModelParams, SonarPose
from p2dx.state import RobotState

LIMIT_HALF_ANGLE_RAD = math.radians(35.0)
"""Half-angle (rad) of the cone of transducers the hard limiter watches."""

_SIDE_TOL_RAD = math.radians(1.0)
"""A transducer within this (rad) of +-90 deg heading looks sideways."""

SONAR = "sonar"
"""The sonar ring's source name in an :class:`~navfusion.observations.Observations` bundle."""


@dataclass(frozen=True, slots=True)
class SonarRing:
    """A sonar ring: each transducer's mounting pose and the roles derived from them.

    Attributes:
        mounts: pose of transducer i on the body (x, y m; heading rad), index = sonar number.
        front, limit_front, side_pairs: see the module doc (sonar numbers).
        max_range_m: the longest range a transducer reports (m).
    """

    mounts: tuple[SonarPose, ...]
    front: tuple[int, ...]
    limit_front: tuple[int, ...]
    side_pairs: tuple[int, int, int, int] | None
    max_range_m: float = SONAR_MAX_RANGE_M

    @classmethod
    def from_mounts(
        cls, mounts: tuple[SonarPose, ...], max_range_m: float = SONAR_MAX_RANGE_M
    ) -> SonarRing:
        """Derive the roles from the mounting poses (see the module doc)."""
        by_heading = sorted(range(len(mounts)), key=lambda i: -mounts[i].heading_rad)
        half = math.pi / 2.0 - _SIDE_TOL_RAD
        front = tuple(
            i for i in by_heading if mounts[i].x_m > 0.0 and abs(mounts[i].heading_rad) < half
        )
        limit = tuple(
            i for i in front if abs(mounts[i].heading_rad) <= LIMIT_HALF_ANGLE_RAD + 1e-9
        )

        def side(sign: float) -> tuple[int, int] | None:
            ids = [
                i for i, m in enumerate(mounts)
                if abs(m.heading_rad - sign * math.pi / 2.0) <= _SIDE_TOL_RAD
            ]
            if len(ids) < 2:
                return None
            ids.sort(key=lambda i: -mounts[i].x_m)
            return (ids[0], ids[-1]) if mounts[ids[0]].x_m > mounts[ids[-1]].x_m else None

        left, right = side(1.0), side(-1.0)
        pairs = (*left, *right) if left and right else None
        return cls(tuple(mounts), front, limit, pairs, max_range_m)  # type: ignore[arg-type]

    @classmethod
    def from_params(cls, params: ModelParams) -> SonarRing:
        """The ring of robot model ``params``."""
        return cls.from_mounts(params.sonar_poses)


@dataclass(frozen=True, slots=True)
class SonarReading:
    """One transducer's last reading: ``range_m`` (m), its ``mount`` on the body, capture time
    ``t`` (s; None if unstamped), the robot pose at capture (None if unknown), age (s) and
    whether it is stale."""

    index: int
    range_m: float
    mount: SonarPose
    t: float | None
    robot_pose: Pose2 | None
    age_s: float
    stale: bool


class SonarObservation(NamedTuple):
    """The sonar ring at one control cycle (an :class:`~navfusion.observations.Observation`;
    a named tuple: immutable and cheap to build once per SIP).

    Attributes:
        source, t, pose, age_s, stale: as for every observation; ``t``/``pose`` are those of the
            newest time-stamped reading (the cycle time if none; pose None if no reading was
            seen arriving), ``stale`` = no transducer has a fresh reading.
        now: the cycle time (s).
        ring: geometry and roles.
        ranges: last range (m) per transducer, stale ones included; None = no reading yet.
        times: capture time (s) per transducer; None = none (an unstamped reading counts as
            captured now).
        fresh: ``ranges`` with stale readings as None: what controllers and limits use.
        stale_indices: transducers whose reading is older than the source's stale age.
        capture_poses: robot pose at capture per transducer (None = not seen arriving).
    """

    source: str
    t: float
    pose: Pose2 | None
    age_s: float
    stale: bool
    now: float
    ring: SonarRing
    ranges: tuple[float | None, ...]
    times: tuple[float | None, ...]
    fresh: tuple[float | None, ...]
    stale_indices: tuple[int, ...]
    capture_poses: tuple[Pose2 | None, ...]

    def age(self, i: int) -> float | None:
        """Age (s) of transducer ``i``'s reading at this cycle, None if it has no time stamp."""
        ts = self.times[i] if i < len(self.times) else None
        return None if ts is None else self.now - ts

    def readings(self) -> Iterator[SonarReading]:
        """Every transducer with a reading (fresh or stale), with its mount and capture pose."""
        stale = set(self.stale_indices)
        for i, r in enumerate(self.ranges):
            if r is None:
                continue
            ts = self.times[i]
            yield SonarReading(
                i, r, self.ring.mounts[i], ts, self.capture_poses[i],
                0.0 if ts is None else self.now - ts, i in stale,
            )


class SonarSource:
    """The sonar ring as an :class:`~navfusion.observations.ObservationSource`.

    Args:
        ring: the ring's geometry (:meth:`SonarRing.from_params`).
        max_age_s: a reading older than this (s) is stale: logged, never used.
    """

    name = SONAR

    def __init__(self, ring: SonarRing, max_age_s: float) -> None:
        self.ring = ring
        self.max_age_s = float(max_age_s)
        self._n = len(ring.mounts)
        self.reset()

    def reset(self) -> None:
        """Forget the capture poses and the newest reading."""
        self._poses: list[Pose2 | None] = [None] * self._n
        self._newest: tuple[float, Pose2] | None = None

    def observe(self, state: RobotState) -> SonarObservation:
        """The ring at ``state.t`` (a reading whose time is older than the stale age is stale)."""
        n = self._n
        poses = self._poses
        times = state.sonar_time
        n_t = len(times)
        if state.sonar_new:
            # the readings that arrived with this SIP are the newest: remember when and where
            here = (state.x, state.y, state.theta)
            for i in state.sonar_new:
                if i < n:
                    poses[i] = here
                    ts = times[i] if i < n_t else None
                    if ts is not None:
                        self._newest = (ts, here)
        raw = state.sonar_range
        n_raw = len(raw)
        fresh: list[float | None] = [None] * n
        stale: list[int] = []
        max_age = self.max_age_s
        now = state.t
        n_fresh = 0
        m = min(n_raw, n)
        # times padded with None to the readings' count (a shorter tuple: no time stamp)
        padded = times if n_t >= m else (*times, *([None] * (m - n_t)))
        for i, r, ts in zip(range(m), raw, padded, strict=False):  # stops at m
            if r is None:
                continue
            if ts is not None and now - ts > max_age:
                stale.append(i)
                continue
            fresh[i] = r
            n_fresh += 1
        ranges = raw if n_raw == n else tuple(raw[i] if i < n_raw else None for i in range(n))
        tms = times if n_t == n else tuple(times[i] if i < n_t else None for i in range(n))
        if self._newest is not None:
            t, pose = self._newest
        else:  # no reading seen arriving (sonar_new): the newest time stamp, pose unknown
            t = max((x for x in tms if x is not None), default=now)
            pose = None
        return SonarObservation(
            SONAR, t, pose, now - t, n_fresh == 0, now,
            self.ring, ranges, tms, tuple(fresh), tuple(stale), tuple(poses),
        )
