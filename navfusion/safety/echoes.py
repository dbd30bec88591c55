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
* No echo (r >= max range - tolerance): free space up to the maximum range but no obstacle.
* Free space carves: a new reading of range r (an echo or none) removes the remembered points
  that lie within ``carve_half_angle_rad`` of its axis (the main lobe, where the transducer
  reliably returns the first echo) and nearer than ``r - carve_tol_m``: the arc edges of
  earlier readings that this one sees through (phantoms that would close a door). Points off
  the lobe's core, or within the tolerance of the new range, stay.
* Readings beyond ``keep_m`` are not stored (the robot re-senses them on its way).

Every point carries a *slack* (m): how far the real obstacle point may be from the stored one.
It sums half the arc step, half a cell's diagonal (points are snapped to a ``cell_m`` grid so a
robot standing still does not fill the memory), the range tolerance, and the travel ``abs(v) *
lag_s`` between the firing and the SIP that carried it. Memory is bounded: at most ``capacity``
points (the oldest is evicted first; :attr:`EchoMemory.evicted` counts it).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from p2dx.conventions import SIP_CYCLE_S, SONAR_MAX_RANGE_M, SONAR_MIN_RANGE_M
from p2dx.params import SonarPose

TURN_WEIGHT_M = 0.3
"""Travel (m) counted per rad of turning (drift from heading error grows with the turn too)."""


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
    keep_travel_m: float = 5.0
    near_m: float = 0.5
    cell_m: float = 0.04
    arc_step_m: float = 0.03
    lag_s: float = SIP_CYCLE_S
    capacity: int = 512
    carve_half_angle_rad: float = math.radians(7.5)
    carve_tol_m: float = 0.05
    stale_carve_s: float = 2.0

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

    def __init__(self, poses: Sequence[SonarPose], config: EchoConfig | None = None,
                 compiled: bool = False) -> None:
        self.compiled = compiled
        """Update and gather by the compiled kernels (:mod:`navfusion.safety.compiled_echoes`:
        the same points)."""
        self.poses = tuple(poses)
        self.config = config if config is not None else EchoConfig()
        cap = self.config.capacity
        self._xy = np.zeros((cap, 2))
        self._slack = np.zeros(cap)
        self._t = np.full(cap, -math.inf)
        self._sonar = np.full(cap, -1, dtype=int)
        self._used = np.zeros(cap, dtype=bool)
        self._keys = np.zeros(cap, dtype=np.int64)  # grid cell (ix << 32) + (iy & 0xFFFFFFFF)
        self._s = np.zeros(cap)  # robot travel (m) when the point was last seen
        self._travel = 0.0
        self._last_pose: tuple[float, float, float] | None = None
        self._last_key: tuple | None = None  # update's arguments last time
        self._last_time: list[float | None] = [None] * len(self.poses)
        self._t_now = 0.0
        self._pa: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        self._reach = 0.0  # farthest transducer from the axle centre (m), with _pa
        self.evicted = 0
        """Points evicted younger than ``keep_s`` because the memory was full."""
        self.carved = 0
        """Points removed because a newer reading saw free space through them."""
        if compiled:  # the kernel's preallocated state and output (compiled_echoes.update)
            from navfusion.safety.compiled_echoes import update

            self._kernel = update  # looked up once, not at every cycle (it imports numba)
            n_s = len(self.poses)
            self._last_arr = np.full(n_s, math.nan)  # _last_time, NaN = never
            # its minimum (NaN: some transducer never read), handed back by the kernel
            self._oldest = math.nan if n_s else math.inf
            self._cfg_arr = _cfg_array(self.config)
            self._counts = np.zeros(4, dtype=np.int64)
            self._n = 0  # points gathered by the last update (counts[N_POINTS])
            self._out = (np.zeros((cap, 2)), np.zeros((cap, 2)), np.zeros(cap), np.zeros(cap),
                         np.zeros(cap, dtype=int))
            self._in = (np.full(n_s, math.nan), np.full(n_s, math.nan))

    def reset(self) -> None:
        """Forget every echo."""
        self.__init__(self.poses, self.config, self.compiled)  # type: ignore[misc]

    def __len__(self) -> int:
        return int(np.count_nonzero(self._used))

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
        Returns the number of points added. A second call with the same arguments (the
        same SIP) adds, carves and forgets nothing and returns 0.
        """
        # the planner and the filter share one memory (docs/planner.md "Centring in a tight
        # passage"), and each folds the cycle's SIP: the second call, with the same
        # arguments, would change nothing, so it does nothing
        key = (t, pose, vel, tuple(ranges), tuple(times))
        if key == self._last_key:
            return 0
        self._last_key = key
        cfg = self.config
        x, y, th = pose
        if self._last_pose is not None:
            lx0, ly0, lt0 = self._last_pose
            self._travel += math.hypot(x - lx0, y - ly0) + TURN_WEIGHT_M * abs(
                math.remainder(th - lt0, math.tau))
        self._last_pose = (x, y, th)
        if self.compiled:
            return self._update_compiled(t, pose, vel, ranges, times)
        lag_turn = abs(vel[1]) * cfg.lag_s
        slack0 = cfg.base_slack_m + abs(vel[0]) * cfg.lag_s
        rows: list[tuple[int, float, float]] = []  # (sonar, radius, extra slack)
        seen: list[tuple[int, float]] = []  # every new reading: (sonar, range) for carving
        for i in range(len(self.poses)):
            r = ranges[i] if i < len(ranges) else None
            ts = times[i] if i < len(times) else None
            if r is None or ts is None or ts == self._last_time[i]:
                continue
            self._last_time[i] = ts
            seen.append((i, float(r)))
            if r >= cfg.max_range_m - cfg.no_echo_tol_m or r > cfg.keep_m:
                continue  # no echo, or too far to matter before the next reading
            if r <= cfg.min_range_m:
                rows.append((i, 0.5 * cfg.min_range_m, 0.5 * cfg.min_range_m))
            else:
                rows.append((i, float(r), 0.0))
        if seen and cfg.carve_half_angle_rad > 0.0 and self._used.any():
            self._t_now = t
            self._carve(pose, seen)
        added = 0
        if rows:
            sx, sy, sh = self._pose_arrays()
            idx = np.array([r[0] for r in rows])
            rad = np.array([r[1] for r in rows])
            extra = np.array([r[2] for r in rows])
            half = cfg.cone_half_angle_rad + lag_turn
            n = np.maximum(2, np.ceil(2.0 * half * rad / cfg.arc_step_m).astype(int) + 1)
            rep = np.repeat(np.arange(len(rows)), n)
            pos = np.arange(int(n.sum())) - np.repeat(np.cumsum(n) - n, n)
            a = sh[idx][rep] + half * (2.0 * pos / (n[rep] - 1) - 1.0)
            lx = sx[idx][rep] + rad[rep] * np.cos(a)
            ly = sy[idx][rep] + rad[rep] * np.sin(a)
            c, s = math.cos(th), math.sin(th)
            added = self._insert(x + c * lx - s * ly, y + s * lx + c * ly,
                                 slack0 + extra[rep], t, idx[rep])
        self._forget(t, x, y)
        return added

    def _update_compiled(self, t: float, pose: tuple[float, float, float],
                         vel: tuple[float, float], ranges: Sequence[float | None],
                         times: Sequence[float | None]) -> int:
        """The rest of :meth:`update`, and the gathering of :meth:`points`, as one call of
        :func:`navfusion.safety.compiled_echoes.update` (the same points)."""
        pa = self._pa
        sx, sy, sh = pa if pa is not None else self._pose_arrays()
        rng, tms = self._in
        n_s = len(self.poses)
        if len(ranges) == n_s and len(times) == n_s:
            rng[:] = ranges  # None -> NaN
            tms[:] = times
        else:
            rng.fill(math.nan)
            tms.fill(math.nan)
            m = min(n_s, len(ranges), len(times))
            rng[:m] = ranges[:m]
            tms[:m] = times[:m]
        counts = self._counts
        self._oldest = self._kernel(
            self._xy, self._slack, self._t, self._sonar, self._used, self._keys, self._s,
            self._last_arr, sx, sy, sh, rng, tms, self._cfg_arr, t, pose[0], pose[1], pose[2],
            vel[0], vel[1], self._travel, self._reach, *self._out, counts)
        added, self.carved, self.evicted, self._n = counts.tolist()  # compiled_echoes' order
        return added

    def _carve(self, pose: tuple[float, float, float], seen: list[tuple[int, float]]) -> None:
        """Drop remembered points that a new reading sees through (see the module docstring)."""
        cfg = self.config
        x, y, th = pose
        sx, sy, sh = self._pose_arrays()
        idx = np.fromiter((i for i, _ in seen), dtype=int, count=len(seen))
        rng = np.fromiter((r for _, r in seen), dtype=float, count=len(seen))
        c, s = math.cos(th), math.sin(th)
        wx = x + c * sx[idx] - s * sy[idx]
        wy = y + s * sx[idx] + c * sy[idx]
        wh = th + sh[idx]
        k = self._used.nonzero()[0]
        px = self._xy[k, 0]
        py = self._xy[k, 1]
        # cheap first: only points nearer than the longest new range can be seen through
        r_top = float(rng.max()) - cfg.carve_tol_m
        r_top += self._reach  # transducer offset from the axle
        cand = ((px - x) ** 2 + (py - y) ** 2 < r_top * r_top).nonzero()[0]
        if not len(cand):
            return
        k = k[cand]
        dx = px[cand][None, :] - wx[:, None]
        dy = py[cand][None, :] - wy[:, None]
        dist = np.sqrt(dx * dx + dy * dy)
        # the angle off the axis is <= a  <=>  (the point's component along the axis) >=
        # dist cos(a): no arctan, no wrap-around
        along = dx * np.cos(wh)[:, None] + dy * np.sin(wh)[:, None]
        through = (dist >= cfg.min_range_m) & (dist + cfg.carve_tol_m <= rng[:, None])
        stale = (self._t_now - self._t[k]) >= cfg.stale_carve_s
        hit = through & ((along >= dist * math.cos(cfg.carve_half_angle_rad)) | (
            (along >= dist * math.cos(cfg.cone_half_angle_rad)) & stale[None, :]))
        gone = k[hit.any(axis=0)]
        if len(gone):
            self._used[gone] = False
            self.carved += len(gone)

    def _pose_arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        if self._pa is None:
            self._pa = (np.array([p.x_m for p in self.poses]),
                        np.array([p.y_m for p in self.poses]),
                        np.array([p.heading_rad for p in self.poses]))
            self._reach = float(np.hypot(self._pa[0], self._pa[1]).max())
        return self._pa

    def _insert(self, wx: np.ndarray, wy: np.ndarray, slack: np.ndarray, t: float,
                sonar: np.ndarray) -> int:
        """Snap to the grid; refresh known cells (time, larger slack), take free slots (or the
        oldest) for new ones. Vectorised over every point of the cycle."""
        q = self.config.cell_m
        ix = np.floor(wx / q).astype(np.int64)
        iy = np.floor(wy / q).astype(np.int64)
        key = (ix << 32) + (iy & 0xFFFFFFFF)
        order = np.lexsort((-slack, key))  # per cell, the largest slack first
        key, slack, sonar = key[order], slack[order], sonar[order]
        first = np.empty(len(key), dtype=bool)
        first[0] = True
        np.not_equal(key[1:], key[:-1], out=first[1:])
        key, slack, sonar = key[first], slack[first], sonar[first]
        used = self._used
        slots_used = used.nonzero()[0]
        known = np.zeros(len(key), dtype=bool)
        if len(slots_used):
            kk = self._keys[slots_used]
            o = np.argsort(kk)
            ks = kk[o]
            pos = np.minimum(np.searchsorted(ks, key), len(ks) - 1)
            known = ks[pos] == key
        if known.any():
            slots = slots_used[o[pos[known]]]
            self._t[slots] = t
            self._s[slots] = self._travel
            self._sonar[slots] = sonar[known]
            self._slack[slots] = np.maximum(self._slack[slots], slack[known])
        new = ~known
        n = int(np.count_nonzero(new))
        if n == 0:
            return 0
        free = (~used).nonzero()[0]
        if len(free) < n:
            need = min(n - len(free), len(used))
            age = np.where(used, self._t, np.inf)
            # the oldest, the lowest slot first among equally old ones (a stable sort: the
            # compiled kernel takes the same points)
            old = np.argsort(age, kind="stable")[:need]
            self.evicted += int(np.count_nonzero(t - self._t[old] <= self.config.keep_s))
            used[old] = False
            free = (~used).nonzero()[0]
        k = free[:n]
        nk = key[new][: len(k)]
        self._keys[k] = nk
        self._xy[k, 0] = ((nk >> 32) + 0.5) * q
        self._xy[k, 1] = (((nk & 0xFFFFFFFF) ^ 0x80000000) - 0x80000000 + 0.5) * q
        self._slack[k] = slack[new][: len(k)]
        self._t[k] = t
        self._s[k] = self._travel
        self._sonar[k] = sonar[new][: len(k)]
        used[k] = True
        return len(k)

    def _forget(self, t: float, x: float, y: float) -> None:
        cfg = self.config
        d = np.hypot(self._xy[:, 0] - x, self._xy[:, 1] - y)
        far = (d > cfg.keep_m) | ((t - self._t > cfg.keep_s) & (d > cfg.near_m)) | (
            self._travel - self._s > cfg.keep_travel_m)
        self._used &= ~far

    # -- output -----------------------------------------------------------------------------

    def points(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(xy (n, 2) m odometry frame, slack (n,) m, time (n,) s, sonar index (n,))."""
        if self.compiled:  # gathered by the last update (views, valid until the next)
            n = self._n
            o_xy, _, o_slack, o_t, o_sonar = self._out
            return o_xy[:n], o_slack[:n], o_t[:n], o_sonar[:n]
        k = self._used.nonzero()[0]
        return self._xy[k], self._slack[k], self._t[k], self._sonar[k]

    def local_points(self) -> tuple[np.ndarray, np.ndarray]:
        """Compiled path only: (xy (n, 2) m in the robot frame at the last update's pose, slack
        (n,) m), the points of :meth:`points` in its order (views, valid until the next)."""
        n = self._n
        return self._out[1][:n], self._out[2][:n]

    def silent(self, t: float, max_age_s: float) -> tuple[int, ...]:
        """Transducers with no reading for more than ``max_age_s`` (s) at time ``t`` (or never)."""
        if self.compiled:  # NaN (never) compares False: silent
            # t - ts only grows as ts falls (rounding is monotonic): the oldest decides for
            # all, and a NaN (never) makes the minimum NaN, so the full test below (the
            # update kernel hands the minimum back: no numpy call here)
            if t - self._oldest <= max_age_s:
                return ()
            return tuple(i for i, ts in enumerate(self._last_arr.tolist())
                         if not t - ts <= max_age_s)
        return tuple(
            i for i, ts in enumerate(self._last_time) if ts is None or t - ts > max_age_s
        )


def _cfg_array(cfg: EchoConfig) -> np.ndarray:
    """The configuration as :mod:`navfusion.safety.compiled_echoes` reads it (its indices),
    each value computed as the numpy path computes it."""
    return np.array([
        cfg.cone_half_angle_rad, cfg.min_range_m, cfg.max_range_m - cfg.no_echo_tol_m,
        cfg.keep_s, cfg.keep_m, cfg.keep_travel_m, cfg.near_m, cfg.cell_m, cfg.arc_step_m,
        cfg.lag_s, cfg.carve_half_angle_rad, cfg.carve_tol_m, cfg.stale_carve_s,
        cfg.base_slack_m, math.cos(cfg.carve_half_angle_rad), math.cos(cfg.cone_half_angle_rad),
    ])
