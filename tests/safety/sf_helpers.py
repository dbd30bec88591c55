"""Helpers for the safety tests: states, and the mock's own physics as the reference sweep."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from firmware_mock.physics import Drive, MotionLimits
from firmware_mock.world import Pose
from navfusion.safety.admissible import FilterParams
from p2dx.footprint import Footprint, distance_to_points
from p2dx.state import RobotState

TICK_S = 0.01


def state(x=0.0, y=0.0, theta=0.0, v=0.0, w=0.0, t=0.0, ranges=None, times=None, new=(),
          bumpers_front=0, stall=False) -> RobotState:
    rs = tuple(ranges) if ranges is not None else (5.0,) * 16
    ts = tuple(times) if times is not None else tuple(t for _ in rs)
    return RobotState(t=t, seq=1, x=x, y=y, theta=theta, v=v, omega=w, left_vel=v,
                      right_vel=v, battery_v=12.5, stall_left=stall, stall_right=stall,
                      bumpers_front=bumpers_front, sonar_range=rs, sonar_time=ts,
                      sonar_new=frozenset(new))


def mock_sweep(v0: float, w0: float, prev: tuple[float, float], cmd: tuple[float, float],
               p: FilterParams, fp: Footprint) -> list[tuple[float, float, float]]:
    """Poses (m, rad) the mock's motor server drives through: ``prev`` for the latency,
    ``cmd`` for the hold time, then STOP until at rest (its 10 ms ticks, its ramps)."""
    dyn = p.dyn
    lim = MotionLimits(
        trans_vel_max=2000, rot_vel_max=1000,
        trans_accel=dyn.accel_v * 1000.0, trans_decel=dyn.decel_v * 1000.0,
        rot_accel=math.degrees(dyn.accel_w), rot_decel=math.degrees(dyn.decel_w),
    )
    d = Drive(world=None, footprint=fp, start=Pose(0.0, 0.0, 0.0), limits=lim)
    d.v, d.w = v0 * 1000.0, math.degrees(w0)
    poses = [(d.x, d.y, d.theta)]

    def run(setp: tuple[float, float] | None, dur: float) -> None:
        if setp is None:
            d.stop()
        else:
            d.set_vel(setp[0] * 1000.0)
            d.set_rvel(math.degrees(setp[1]))
        for _ in range(int(round(dur / TICK_S))):
            d.step(TICK_S, enabled=True)
            poses.append((d.x, d.y, d.theta))

    run(prev, p.latency_s)
    run(cmd, p.hold_s)
    d.stop()
    for _ in range(2000):
        if not d.moving:
            break
        d.step(TICK_S, enabled=True)
        poses.append((d.x, d.y, d.theta))
    return poses


def min_distance(fp: Footprint, poses: Sequence[tuple[float, float, float]],
                 pts: np.ndarray) -> np.ndarray:
    """Per point: the smallest footprint distance (m) over the poses."""
    best = np.full(len(pts), math.inf)
    for x, y, th in poses:
        best = np.minimum(best, distance_to_points(fp, x, y, th, pts))
    return best


def closed_loop(segments: np.ndarray, start: tuple[float, float, float], fused, p: FilterParams,
                fp: Footprint, cycles: int = 40, use_filter: bool = True,
                spacing: float = 0.02) -> tuple[Drive, float]:
    """The filter in closed loop with the mock's motor server: every 0.1 s the fused command
    ``fused(pose, vel)`` goes through :func:`admit` (echoes = the walls sampled every
    ``spacing`` m, slack = half of it, perfectly remembered) and takes effect ``p.latency_s``
    later. Returns the drive and the smallest footprint clearance to the walls (m)."""
    from firmware_mock.world import World
    from navfusion.safety.admissible import admit
    from p2dx.footprint import distance_to_world

    segs = np.asarray(segments, dtype=float).reshape(-1, 4)
    world = World("walls", segs)
    pts = []
    for x1, y1, x2, y2 in segs:
        n = max(2, int(math.ceil(math.hypot(x2 - x1, y2 - y1) / spacing)) + 1)
        u = np.linspace(0.0, 1.0, n)[:, None]
        pts.append(np.array([x1, y1]) + u * np.array([x2 - x1, y2 - y1]))
    echo = np.concatenate(pts)
    slack = np.full(len(echo), spacing / 2)
    d = Drive(world=world, footprint=fp, start=Pose(*start))
    pending: list[tuple[float, tuple[float, float]]] = []
    sent: list[tuple[float, float]] = []
    t = 0.0
    best = math.inf
    ticks = int(round(0.1 / TICK_S))
    for _ in range(cycles):
        v0, w0 = d.v / 1000.0, math.radians(d.w)
        u = fused((d.x, d.y, d.theta), (v0, w0))
        if use_filter:
            c, s = math.cos(d.theta), math.sin(d.theta)
            dx, dy = echo[:, 0] - d.x, echo[:, 1] - d.y
            local = np.stack([c * dx + s * dy, -s * dx + c * dy], axis=1)
            r = admit(u, (1.0, 1.0), (v0, w0), sent[::-1] or [(0.0, 0.0)], local, slack, fp, p)
            u = (r.v, r.w)
        sent.append(u)
        pending.append((t + p.latency_s, u))
        for _ in range(ticks):
            while pending and pending[0][0] <= t + 1e-9:
                cmd = pending.pop(0)[1]
                d.set_vel(cmd[0] * 1000.0)
                d.set_rvel(math.degrees(cmd[1]))
            d.step(TICK_S, enabled=True)
            t += TICK_S
            best = min(best, distance_to_world(fp, d.x, d.y, d.theta, segs, np.zeros((0, 3))))
    return d, best
