"""A route on the map: the global planner's path as the fused loop's moving goal (docs/maps.md).

Every cycle :meth:`Route.target` gives the goal controller a *carrot*: the point ``lookahead_m``
(m) further along the path than the robot's projection on it; near the end the carrot is the
waypoint itself, with its tolerance (so the loop's goal stop is the waypoint's). Intermediate
carrots carry tolerance 0: the loop never stops on one.

Replanning (:meth:`Route.observe`, once per cycle with the cycle's observations):

* **blocked**: a fresh sonar echo the map does not show lies on the path ahead (within
  ``inflate_m`` of it, within ``look_m`` along it): the echo is added to the planner's grid
  (:meth:`~navfusion.planner.GlobalPlanner.block`) and the path replanned from the robot;
* **no progress**: the distance still to go along the path has not shrunk by ``progress_m``
  in ``stuck_s`` (s): replanned with what has been blocked so far.

Replans are at least ``min_replan_s`` apart, and a blocking echo is forgotten after
``block_ttl_s``: a sonar places an echo only within its 30 deg cone, so a wrong block must
not close a passage for good.

If no path is left with the blocks, they are forgotten and the map alone is tried; if even
that fails, the route keeps its last path (the local controllers and the safety filter keep the
robot safe; the mission's timeout ends the run). Frames: world = map frame (m, rad).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from navfusion.planner import GlobalPlanner, geometry_of_map, path_length

EventFn = Callable[[str, str, dict[str, Any]], None]
"""(kind, detail, fields) of a route event (``plan``, ``replan``, ``no_path``)."""


@dataclass
class RouteConfig:
    """Tuning of the route (m, s).

    Attributes:
        lookahead_m: carrot distance ahead of the robot along the path.
        margin_m: added to the robot's half-width for the planner's inflation.
        look_m: how far ahead along the path an echo can block it.
        echo_max_m: echoes farther than this from the robot are not used to block (a sonar
            cone is 30 deg wide: farther echoes are placed too loosely to close a passage).
        progress_m, stuck_s: replan when the distance to go shrank less than progress_m in
            stuck_s.
        min_replan_s: no replan sooner than this after the last one (a blocked path may wait
            for the next: the local controllers and the safety filter keep the robot clear).
        block_ttl_s: a blocking echo is forgotten this long after it was heard (a person who
            walked away, an echo placed wrong by the wide cone).
    """

    lookahead_m: float = 0.8
    margin_m: float = 0.1
    look_m: float = 2.5
    echo_max_m: float = 1.5
    progress_m: float = 0.3
    stuck_s: float = 12.0
    min_replan_s: float = 3.0
    block_ttl_s: float = 30.0


@dataclass
class Route:
    """The path to the current waypoint and the carrot on it (see the module docstring)."""

    planner: GlobalPlanner
    config: RouteConfig = field(default_factory=RouteConfig)
    on_event: EventFn | None = None
    path: list[tuple[float, float]] = field(default_factory=list)
    goal: tuple[float, float, float] | None = None  # x m, y m, tolerance m
    replans: int = 0
    _blocks: list[tuple[float, float, float]] = field(default_factory=list)  # (t s, x m, y m)
    _last_plan_t: float = -math.inf
    _k: int = 0  # path segment the robot was last projected on
    _best: float = math.inf
    _best_t: float | None = None

    # ------------------------------------------------------------------ goal and plan
    def set_goal(self, x: float, y: float, tolerance_m: float, start: tuple[float, float],
                 t: float = 0.0) -> bool:
        """Head for (x, y) (m) from ``start`` (m); False if there is no path (the route then
        steers straight at the goal)."""
        self.goal = (float(x), float(y), float(tolerance_m))
        return self._replan(start, t, "plan")

    def _replan(self, start: tuple[float, float], t: float, kind: str) -> bool:
        assert self.goal is not None
        gx, gy, _ = self.goal
        self._last_plan_t = t
        ttl = self.config.block_ttl_s
        fresh = [b for b in self._blocks if t - b[0] <= ttl]
        if len(fresh) != len(self._blocks):  # forget old echoes: rebuild the blocked cells
            self._blocks = fresh
            self.planner.clear_blocks()
            self.planner.block([(b[1], b[2]) for b in fresh])
        path = self.planner.plan(start, (gx, gy))
        if path is None and self.planner.blocked.any():
            self.planner.clear_blocks()  # no way round what was heard: the map alone
            self._blocks = []
            path = self.planner.plan(start, (gx, gy))
        ok = path is not None
        if path is None:
            path = self.path or [start, (gx, gy)]
            self._emit("no_path", f"no path to ({gx:g}, {gy:g}) on the map", {})
        else:
            if kind == "replan":
                self.replans += 1
            self._emit(kind, f"{kind} to ({gx:g}, {gy:g}): {path_length(path):.1f} m, "
                       f"{len(path) - 2} corners",
                       {"path": [[round(p[0], 3), round(p[1], 3)] for p in path]})
        self.path, self._k = path, 0
        self._best, self._best_t = math.inf, t
        return ok

    def _emit(self, kind: str, detail: str, fields: dict[str, Any]) -> None:
        if self.on_event is not None:
            self.on_event(kind, detail, fields)

    # ------------------------------------------------------------------ the carrot
    def _project(self, x: float, y: float) -> tuple[int, float]:
        """(segment, distance along the whole path (m)) of the point of the path nearest
        (x, y), searched from the last segment on (the robot does not go back)."""
        p = self.path
        best = (math.inf, self._k, 0.0)
        along = sum(math.dist(p[m], p[m + 1]) for m in range(self._k))
        for k in range(self._k, len(p) - 1):
            (ax, ay), (bx, by) = p[k], p[k + 1]
            ex, ey = bx - ax, by - ay
            ln2 = ex * ex + ey * ey
            u = 0.0 if ln2 == 0 else min(1.0, max(0.0, ((x - ax) * ex + (y - ay) * ey) / ln2))
            d = math.hypot(ax + u * ex - x, ay + u * ey - y)
            if d < best[0] - 1e-9:
                best = (d, k, along + u * math.sqrt(ln2))
            along += math.sqrt(ln2)
        return best[1], best[2]

    def _point_at(self, s: float) -> tuple[float, float]:
        """The path point (m) at distance ``s`` (m) along it (clipped to the ends)."""
        p = self.path
        for k in range(len(p) - 1):
            seg = math.dist(p[k], p[k + 1])
            if s <= seg and seg > 0:
                u = s / seg
                return p[k][0] + u * (p[k + 1][0] - p[k][0]), p[k][1] + u * (p[k + 1][1] - p[k][1])
            s -= seg
        return p[-1]

    def remaining(self, x: float, y: float) -> float:
        """Distance (m) still to go along the path from the robot's projection."""
        k, s = self._project(x, y)
        self._k = k
        return path_length(self.path) - s

    def target(self, x: float, y: float) -> tuple[float, float, float]:
        """The carrot (x m, y m, tolerance m) for a robot at (x, y) (m)."""
        assert self.goal is not None
        k, s = self._project(x, y)
        self._k = k
        total = path_length(self.path)
        if total - s <= self.config.lookahead_m:
            return self.goal
        cx, cy = self._point_at(s + self.config.lookahead_m)
        return cx, cy, 0.0

    # ------------------------------------------------------------------ replanning
    def observe(self, x: float, y: float, t: float, echoes: np.ndarray) -> bool:
        """One cycle's check (robot at (x, y) m, time t s, fresh echo points (N, 2) m in the
        map frame); replans and returns True if the path is blocked or progress stalled."""
        if self.goal is None or len(self.path) < 2:
            return False
        rem = self.remaining(x, y)
        if rem < self._best - self.config.progress_m:
            self._best, self._best_t = rem, t
        cfg = self.config
        if t - self._last_plan_t < cfg.min_replan_s:
            return False
        if len(echoes):
            near = np.hypot(echoes[:, 0] - x, echoes[:, 1] - y) <= cfg.echo_max_m
            ahead = self._ahead(x, y, cfg.look_m)
            hits = echoes[near]
            if len(hits) and len(ahead) >= 2:
                d = _dist_to_polyline(hits, np.array(ahead))
                on_path = hits[d < self.planner.inflate_m - 0.05]
                # an echo in a cell the map already closes is the map's own wall: not news
                news = [p for p in on_path if not self.planner.static[self.planner.index(*p)]]
                if news and self.planner.block(news) > 0:
                    self._blocks += [(t, float(p[0]), float(p[1])) for p in news]
                    self._replan((x, y), t, "replan")
                    return True
        if self._best_t is not None and t - self._best_t >= cfg.stuck_s and rem > cfg.progress_m:
            self._replan((x, y), t, "replan")
            return True
        return False

    def _ahead(self, x: float, y: float, dist: float) -> list[tuple[float, float]]:
        """The path from the robot's projection ``dist`` (m) on."""
        k, s = self._project(x, y)
        pts = [self._point_at(s)]
        p = self.path
        along = s
        total = sum(math.dist(p[m], p[m + 1]) for m in range(k + 1))
        for m in range(k + 1, len(p)):
            if total - along >= dist:
                break
            pts.append(p[m])
            if m < len(p) - 1:
                total += math.dist(p[m], p[m + 1])
        end = self._point_at(s + dist)
        if pts[-1] != end and total - along >= dist:
            pts.append(end)
        return pts


def _dist_to_polyline(pts: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """Distance (m) from each point (N, 2) to the polyline (K, 2)."""
    a, b = poly[:-1], poly[1:]
    e = b - a
    l2 = np.maximum((e * e).sum(axis=1), 1e-18)
    rel = pts[:, None, :] - a[None, :, :]
    u = np.clip((rel * e[None]).sum(axis=2) / l2[None], 0.0, 1.0)
    q = a[None] + u[..., None] * e[None]
    return np.hypot(*(pts[:, None, :] - q).transpose(2, 0, 1)).min(axis=1)


def echo_points(obs: Any, min_m: float = 0.12, max_m: float = 3.0) -> np.ndarray:
    """Fresh sonar echoes of a cycle's observations as points (N, 2) (m) in the frame of the
    capture poses: capture pose, then the transducer mount, then the range on its axis."""
    sonar = getattr(obs, "sonar", None) if obs is not None else None
    if sonar is None:
        return np.zeros((0, 2))
    out = []
    for r in sonar.readings():
        if r.stale or r.robot_pose is None or not (min_m < r.range_m < max_m):
            continue
        x, y, th = r.robot_pose
        c, s = math.cos(th), math.sin(th)
        mx, my = x + c * r.mount.x_m - s * r.mount.y_m, y + s * r.mount.x_m + c * r.mount.y_m
        h = th + r.mount.heading_rad
        out.append((mx + r.range_m * math.cos(h), my + r.range_m * math.sin(h)))
    return np.array(out, float).reshape(-1, 2)


def route_for_map(map_file: str, half_width_m: float, config: RouteConfig | None = None,
                  on_event: EventFn | None = None) -> Route:
    """A route on the map file ``map_file``, inflated by ``half_width_m`` (m) plus the
    config's margin."""
    from firmware_mock.aria_map import load_map

    cfg = config or RouteConfig()
    planner = GlobalPlanner(geometry_of_map(load_map(map_file)),
                            inflate_m=half_width_m + cfg.margin_m)
    return Route(planner, cfg, on_event)
