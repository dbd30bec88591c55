"""Helpers for navfusion tests (conftest.py exposes them as fixtures): synthetic RobotState
values, a ray-cast sonar world and a closed-loop unicycle."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

from navfusion.observations import Observations, collect
from navfusion.sonar import SonarRing, SonarSource
from p2dx.conventions import SONAR_MAX_RANGE_M
from p2dx.params import ModelParams, model_params
from p2dx.state import RobotState

FREE = SONAR_MAX_RANGE_M


def make_state(
    x: float = 0.0,
    y: float = 0.0,
    theta: float = 0.0,
    v: float = 0.0,
    omega: float = 0.0,
    t: float = 0.0,
    seq: int = 1,
    ranges: Sequence[float | None] | None = None,
    sonar_time: Sequence[float | None] | None = None,
    bumpers_front: int = 0,
) -> RobotState:
    """A RobotState in SI; ranges default to 16 x max range (free space), all read at ``t``."""
    rs = tuple(ranges) if ranges is not None else (FREE,) * 16
    ts = tuple(sonar_time) if sonar_time is not None else tuple(
        None if r is None else t for r in rs
    )
    return RobotState(
        t=t, seq=seq, x=x, y=y, theta=theta, v=v, omega=omega,
        left_vel=v, right_vel=v, battery_v=12.5, bumpers_front=bumpers_front,
        sonar_range=rs, sonar_time=ts,
    )


def ranges_with(**kw: float) -> tuple[float | None, ...]:
    """16 free-space ranges with some overridden: ranges_with(s3=0.8, s4=0.8)."""
    r: list[float | None] = [FREE] * 16
    for k, v in kw.items():
        r[int(k[1:])] = v
    return tuple(r)


P2DX_RING = SonarRing.from_params(model_params("p2dx"))


def observe(
    state: RobotState,
    ranges: Sequence[float | None] | None = None,
    ring: SonarRing = P2DX_RING,
    max_age_s: float = 1.0,
) -> Observations:
    """The observation bundle the loop would hand the controllers for ``state`` (through the
    public sonar source); ``ranges`` replaces the state's sonar ranges, all read at state.t."""
    if ranges is not None:
        state = dataclasses.replace(
            state, sonar_range=tuple(ranges),
            sonar_time=tuple(None if r is None else state.t for r in ranges),
        )
    return collect((SonarSource(ring, max_age_s),), state)


def propose(ctrl, state: RobotState, ranges: Sequence[float | None] | None = None):
    """``ctrl``'s proposal for ``state`` with the sonar ``ranges`` (see :func:`observe`)."""
    return ctrl.propose(state, observe(state, ranges))


def _ray_segment(px, py, dx, dy, ax, ay, bx, by):
    ex, ey = bx - ax, by - ay
    den = dx * ey - dy * ex
    if abs(den) < 1e-12:
        return None
    t = ((ax - px) * ey - (ay - py) * ex) / den
    s = ((ax - px) * dy - (ay - py) * dx) / den
    if t >= 0.0 and 0.0 <= s <= 1.0:
        return t
    return None


def _ray_circle(px, py, dx, dy, cx, cy, r):
    fx, fy = px - cx, py - cy
    b = fx * dx + fy * dy
    c = fx * fx + fy * fy - r * r
    disc = b * b - c
    if disc < 0.0:
        return None
    sq = math.sqrt(disc)
    for t in (-b - sq, -b + sq):
        if t >= 0.0:
            return t
    return None


class World:
    """Segments and circles in metres; single-ray sonar along each transducer axis."""

    def __init__(self, segments=(), circles=(), params: ModelParams | None = None):
        self.segments = list(segments)
        self.circles = list(circles)
        self.params = params or model_params("p2dx")

    def ranges(self, x: float, y: float, th: float) -> tuple[float, ...]:
        out = []
        c, s = math.cos(th), math.sin(th)
        for pose in self.params.sonar_poses:
            px = x + c * pose.x_m - s * pose.y_m
            py = y + s * pose.x_m + c * pose.y_m
            a = th + pose.heading_rad
            dx, dy = math.cos(a), math.sin(a)
            best = FREE
            for (ax, ay), (bx, by) in self.segments:
                t = _ray_segment(px, py, dx, dy, ax, ay, bx, by)
                if t is not None and t < best:
                    best = t
            for (cx, cy), r in self.circles:
                t = _ray_circle(px, py, dx, dy, cx, cy, r)
                if t is not None and t < best:
                    best = t
            out.append(max(best, 0.1))
        return tuple(out)

    def clearance(self, x: float, y: float, radius: float = 0.25) -> float:
        """Distance from the robot disc (radius m) to the nearest obstacle (m, < 0 = contact)."""
        best = math.inf
        for (ax, ay), (bx, by) in self.segments:
            ex, ey = bx - ax, by - ay
            L2 = ex * ex + ey * ey
            u = max(0.0, min(1.0, ((x - ax) * ex + (y - ay) * ey) / L2)) if L2 else 0.0
            best = min(best, math.hypot(x - ax - u * ex, y - ay - u * ey))
        for (cx, cy), r in self.circles:
            best = min(best, math.hypot(x - cx, y - cy) - r)
        return best - radius


def run_closed_loop(loop, world: World, start=(0.0, 0.0, 0.0), steps: int = 1500, dt: float = 0.1):
    """Drive a kinematic unicycle with the loop's commands; return (poses, records)."""
    x, y, th = start
    v = w = 0.0
    poses = []
    recs = []
    for k in range(steps):
        st = make_state(x=x, y=y, theta=th, v=v, omega=w, t=k * dt, seq=k + 1,
                        ranges=world.ranges(x, y, th))
        rec = loop.step(st)
        recs.append(rec)
        poses.append((x, y, th))
        if rec.goal_reached:
            break
        v, w = rec.cmd
        x += v * math.cos(th) * dt
        y += v * math.sin(th) * dt
        th = math.atan2(math.sin(th + w * dt), math.cos(th + w * dt))
    return poses, recs
