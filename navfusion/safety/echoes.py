"""A bounded memory of recent sonar echoes, in the odometry frame (m, s, rad).

Sonars fire in sequence and see 30 deg cones with gaps between them, so a wall end seen a
moment ago by a side transducer may be in no cone now; it is still there. Each new reading of
every transducer (front, side, rear) becomes a set of points, kept for ``keep_s`` and while
within ``keep_m`` of the robot:

* An echo at range r (``min_range_m`` < r < ``max_range_m - no_echo_tol_m``): the obstacle is
  somewhere on the arc of radius r across the cone (half-angle ``cone_half_angle_rad``, widened
  by the rotation the robot made since the transducer fired: ``abs(w) * lag_s``), around the
  transducer's mounting pose from the model. The arc is sampled every ``arc_step_m``.
* A blanked reading (r <= ``min_range_m``, the ringdown hides nearer echoes): the obstacle is
  within ``min_range_m``: points at half that radius with a slack of half of it.
* No echo (r >= max range - tolerance): free space up to the maximum range but no obstacle; it
  adds nothing (and clears nothing: a missed specular echo must not erase a wall).
* Readings beyond ``keep_m`` are not stored (the robot re-senses them on its way).

Every point carries a *slack* (m): how far the real obstacle point may be from the stored one.
It sums half the arc step, half a cell's diagonal (points are snapped to a ``cell_m`` grid so a
robot standing still does not fill the memory), the range tolerance, and the travel ``abs(v) *
lag_s`` between the firing and the SIP that carried it. Memory is bounded: at most ``capacity``
points (the oldest is evicted first; :attr:`EchoMemory.evicted` counts it).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from p2dx.conventions import SIP_CYCLE_S, SONAR_MAX_RANGE_M, SONAR_MIN_RANGE_M
from p2dx.params import SonarPose


@dataclass(frozen=True, slots=True)
class EchoConfig:
    """Sensor limits and memory bounds (m, s, rad). Defaults: a P2DX's Polaroid ring."""

    cone_half_angle_rad: float = math.radians(15.0)
    min_range_m: float = SONAR_MIN_RANGE_M
    max_range_m: float = SONAR_MAX_RANGE_M
    no_echo_tol_m: float = 0.02
    range_tol_m: float = 0.02
    keep_s: float = 10.0
    keep_m: float = 2.5
    cell_m: float = 0.04
    arc_step_m: float = 0.03
    lag_s: float = SIP_CYCLE_S
    capacity: int = 512

    @property
    def base_slack_m(self) -> float:
        """Slack (m) of every stored point before the motion term."""
        return 0.5 * self.arc_step_m + 0.5 * math.sqrt(2.0) * self.cell_m + self.range_tol_m


def arc_points(
    pose: SonarPose, r: float, half_angle: float, step_m: float
) -> np.ndarray:
    """(n, 2) robot-frame points on the arc of radius ``r`` (m) across the cone, spaced <=
    ``step_m`` along the arc, ends included."""
    span = 2.0 * half_angle
    n = max(2, int(math.ceil(span * r / step_m)) + 1)
    a = pose.heading_rad + np.linspace(-half_angle, half_angle, n)
    return np.stack([pose.x_m + r * np.cos(a), pose.y_m + r * np.sin(a)], axis=1)


class EchoMemory:
    """Recent echo points in the odometry frame; :meth:`update` once per SIP."""

    def __init__(self, poses: Sequence[SonarPose], config: EchoConfig | None = None) -> None:
        self.poses = tuple(poses)
        self.config = config if config is not None else EchoConfig()
        cap = self.config.capacity
        self._xy = np.zeros((cap, 2))
        self._slack = np.zeros(cap)
        self._t = np.full(cap, -math.inf)
        self._sonar = np.full(cap, -1, dtype=int)
        self._used = np.zeros(cap, dtype=bool)
        self._slot: dict[tuple[int, int], int] = {}
        self._key: list[tuple[int, int] | None] = [None] * cap
        self._last_time: list[float | None] = [None] * len(self.poses)
        self.evicted = 0
        """Points evicted younger than ``keep_s`` because the memory was full."""

    def reset(self) -> None:
        """Forget every echo."""
        self.__init__(self.poses, self.config)  # type: ignore[misc]

    def __len__(self) -> int:
        return int(self._used.sum())

    # -- input ------------------------------------------------------------------------------

    def update(
        self,
        t: float,
        pose: tuple[float, float, float],
        vel: tuple[float, float],
        ranges: Sequence[float | None],
        times: Sequence[float | None],
    ) -> int:
        """Add the readings that are new since the last call; forget what is too old or far.

        Args:
            t: the SIP's clock time (s).
            pose: odometry (x m, y m, theta rad) at this SIP.
            vel: measured (v m/s, w rad/s) (sizes the firing-to-SIP motion slack).
            ranges: last range (m) of every transducer, None = never read.
            times: clock time (s) of each transducer's last reading, None = never.
        Returns the number of points added.
        """
        cfg = self.config
        x, y, th = pose
        lag_turn = abs(vel[1]) * cfg.lag_s
        slack = cfg.base_slack_m + abs(vel[0]) * cfg.lag_s
        new_pts: list[np.ndarray] = []
        new_slack: list[float] = []
        new_sonar: list[int] = []
        for i, p in enumerate(self.poses):
            r = ranges[i] if i < len(ranges) else None
            ts = times[i] if i < len(times) else None
            if r is None or ts is None or ts == self._last_time[i]:
                continue
            self._last_time[i] = ts
            if r >= cfg.max_range_m - cfg.no_echo_tol_m or r > cfg.keep_m:
                continue  # no echo, or too far to matter before the next reading
            extra = 0.0
            if r <= cfg.min_range_m:
                r = 0.5 * cfg.min_range_m
                extra = 0.5 * cfg.min_range_m
            pts = arc_points(p, r, cfg.cone_half_angle_rad + lag_turn, cfg.arc_step_m)
            new_pts.append(pts)
            new_slack.append(slack + extra)
            new_sonar.append(i)
        added = 0
        if new_pts:
            c, s = math.cos(th), math.sin(th)
            for pts, sl, i in zip(new_pts, new_slack, new_sonar, strict=True):
                wx = x + c * pts[:, 0] - s * pts[:, 1]
                wy = y + s * pts[:, 0] + c * pts[:, 1]
                added += self._insert(wx, wy, sl, t, i)
        self._forget(t, x, y)
        return added

    def _insert(self, wx: np.ndarray, wy: np.ndarray, slack: float, t: float, sonar: int) -> int:
        q = self.config.cell_m
        ix = np.floor(wx / q).astype(np.int64)
        iy = np.floor(wy / q).astype(np.int64)
        n = 0
        for key in set(zip(ix.tolist(), iy.tolist(), strict=True)):
            k = self._slot.get(key)
            if k is None:
                k = self._free_slot(t)
                self._slot[key] = k
                self._key[k] = key
                self._xy[k] = ((key[0] + 0.5) * q, (key[1] + 0.5) * q)
                self._slack[k] = slack
                self._used[k] = True
                n += 1
            else:
                self._slack[k] = max(self._slack[k], slack)
            self._t[k] = t
            self._sonar[k] = sonar
        return n

    def _free_slot(self, t: float) -> int:
        free = np.flatnonzero(~self._used)
        if len(free):
            return int(free[0])
        k = int(np.argmin(self._t))
        if t - self._t[k] <= self.config.keep_s:
            self.evicted += 1
        self._drop(np.array([k]))
        return k

    def _drop(self, idx: Iterable[int]) -> None:
        for k in idx:
            key = self._key[int(k)]
            if key is not None:
                self._slot.pop(key, None)
                self._key[int(k)] = None
            self._used[int(k)] = False
            self._t[int(k)] = -math.inf

    def _forget(self, t: float, x: float, y: float) -> None:
        cfg = self.config
        u = self._used
        far = (np.hypot(self._xy[:, 0] - x, self._xy[:, 1] - y) > cfg.keep_m) | (
            t - self._t > cfg.keep_s
        )
        gone = np.flatnonzero(u & far)
        if len(gone):
            self._drop(gone)

    # -- output -----------------------------------------------------------------------------

    def points(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(xy (n, 2) m odometry frame, slack (n,) m, time (n,) s, sonar index (n,))."""
        k = np.flatnonzero(self._used)
        return self._xy[k], self._slack[k], self._t[k], self._sonar[k]

    def silent(self, t: float, max_age_s: float) -> tuple[int, ...]:
        """Transducers with no reading for more than ``max_age_s`` (s) at time ``t`` (or never)."""
        return tuple(
            i for i, ts in enumerate(self._last_time) if ts is None or t - ts > max_age_s
        )
