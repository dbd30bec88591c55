"""The fused control loop: one :meth:`FusedLoop.step` per SIP (never on its own timer).

The driver does only::

    loop = build_loop(spec, params, goal_xy=(15.0, 5.0), goal_tolerance_m=0.2)
    while True:
        state = robot.wait_for_sip()          # a p2dx.state.RobotState
        rec = loop.step(state)                # controllers -> fusion -> hard limits
        robot.set_velocity(*rec.cmd)          # (v m/s, w rad/s)
        log.write(rec.to_json())              # design.md "cycle" record

Each step: mark stale sonar readings (older than ``spec.stale_sonar_s``) unusable, count missed
SIPs (seq gap, or a time gap > 1.5 cycles), run every controller, fuse by ``spec.method``, apply
:mod:`navfusion.limits`, stop at the goal, and measure the compute time with the injectable
``timer`` (overrun = longer than ``spec.overrun_budget_s``).

Prior (``dif``/``kf`` with ``prior="random_walk"``): the previous command actually sent (after
limits) with the previous posterior variance plus Q = (a_max dt)^2, (alpha_max dt)^2, dt the
SIP interval clipped to [cycle/2, 1 s]. On a channel where no controller has an opinion the
command is 0 (the prior alone never drives the robot).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from navfusion import baselines
from navfusion.config import FusionSpec, check_spec
from navfusion.controllers import CONTROLLERS, Controller, Proposal, build_controller
from navfusion.controllers.goal import GoalController
from navfusion.fusion import (
    NO_INFO,
    Info,
    dif_fuse,
    dif_fuse_matrix,
    kf_fuse,
    kf_fuse_matrix,
    predict_random_walk,
    predict_random_walk_matrix,
)
from navfusion.limits import apply_limits
from navfusion.safety.guard import DEFAULT_BAUD, SafetyGuard, SafetyRecord
from p2dx.conventions import SONAR_COUNT
from p2dx.params import ModelParams
from p2dx.state import RobotState

Timer = Callable[[], float]


def _f(x: float) -> float | None:
    """JSON-safe float: non-finite -> None."""
    return x if math.isfinite(x) else None


@dataclass(frozen=True, slots=True)
class ControllerRecord:
    """One controller's proposal: u = (v m/s, w rad/s), info = (Iv, Iw) in (m/s)^-2, (rad/s)^-2;
    ``strength`` (method ``priority`` only): the effective ARIA strength (s_v, s_w) in [0, 1] it
    entered the resolver with (configured strength x the controller's own)."""

    u: tuple[float, float]
    info: tuple[float, float]
    detail: dict[str, Any] | None = None
    strength: tuple[float, float] | None = None


@dataclass(frozen=True, slots=True)
class FusedRecord:
    """Fusion output before limits and the prior it started from.

    For ``dif``/``kf``: info = posterior information (Yv, Yw); prior_u/prior_info = the random-
    walk prior (zeros with prior "none"). Check: Y = Y^- + sum I_j, u = (Y^- u^- + sum I_j u_j)/Y
    on every channel where sum I_j > 0 (otherwise u = 0). For the baselines info = sum I_j and
    the prior is zero; ``strength`` (``priority`` only) is the resolver's total strength used
    per channel, in [0, 1].
    """

    u: tuple[float, float]
    info: tuple[float, float]
    prior_u: tuple[float, float]
    prior_info: tuple[float, float]
    strength: tuple[float, float] | None = None


@dataclass(frozen=True, slots=True)
class LoopCounters:
    """Running totals since the loop was built (or reset)."""

    cycles: int
    stale_readings: int
    missed_sips: int
    overruns: int


@dataclass(frozen=True, slots=True)
class CycleRecord:
    """Everything one control cycle decided, in SI units. :meth:`to_json` = design.md schema.

    Attributes:
        t: s since the loop's first step; clock_t: the SIP's clock time (s); seq: SIP counter.
        pose: odometry (x m, y m, theta rad); vel: measured (v m/s, w rad/s).
        sonar: 16 last ranges (m), None where no reading yet (stale ones included).
        controllers: name -> proposal, in run order.
        fused: fusion output and prior; method: fusion method name.
        cmd: (v m/s, w rad/s) to send, after limits; limits: names of the limits that acted.
        goal: (x, y) m; goal_reached: within tolerance (cmd is then (0, 0)).
        stale_sonars: indices whose reading was older than the stale age (not used).
        missed_sips: SIPs missing just before this one (seq gap or time gap).
        overrun: compute time above budget; compute_s: measured compute time (s).
        counters: running totals.
    """

    t: float
    clock_t: float
    seq: int
    pose: tuple[float, float, float]
    vel: tuple[float, float]
    sonar: tuple[float | None, ...]
    controllers: dict[str, ControllerRecord]
    fused: FusedRecord
    method: str
    cmd: tuple[float, float]
    limits: tuple[str, ...]
    goal: tuple[float, float]
    goal_reached: bool
    stale_sonars: tuple[int, ...]
    missed_sips: int
    overrun: bool
    compute_s: float
    counters: LoopCounters
    safety: SafetyRecord | None = None
    """The safety filter's record (issue 11); None when it is switched off."""

    def to_json(self) -> dict[str, Any]:
        """The design.md ``{"type": "cycle", ...}`` object (a JSON-ready dict, SI units)."""
        ctrl: dict[str, Any] = {}
        for name, c in self.controllers.items():
            e: dict[str, Any] = {"u": [c.u[0], c.u[1]], "info": [_f(c.info[0]), _f(c.info[1])]}
            if c.detail:
                e["detail"] = c.detail
            if c.strength is not None:
                e["strength"] = [c.strength[0], c.strength[1]]
            ctrl[name] = e
        fz = self.fused
        cn = self.counters
        fused: dict[str, Any] = {
            "method": self.method,
            "u": list(fz.u),
            "info": [_f(fz.info[0]), _f(fz.info[1])],
            "prior": {"u": list(fz.prior_u), "info": [_f(x) for x in fz.prior_info]},
        }
        if fz.strength is not None:
            fused["strength"] = [fz.strength[0], fz.strength[1]]
        out = {
            "type": "cycle",
            "t": self.t,
            "clock_t": self.clock_t,
            "seq": self.seq,
            "pose": list(self.pose),
            "vel": list(self.vel),
            "sonar": list(self.sonar),
            "controllers": ctrl,
            "fused": fused,
            "cmd": list(self.cmd),
            "limits": list(self.limits),
            "goal": list(self.goal),
            "goal_reached": self.goal_reached,
            "stale_sonars": list(self.stale_sonars),
            "missed_sips": self.missed_sips,
            "overrun": self.overrun,
            "compute_s": self.compute_s,
            "counters": {
                "cycles": cn.cycles,
                "stale_readings": cn.stale_readings,
                "missed_sips": cn.missed_sips,
                "overruns": cn.overruns,
            },
        }
        # -- safety filter (issue 11) --
        out["safety"] = self.safety.to_json() if self.safety is not None else None
        return out


class FusedLoop:
    """Controllers + fusion + limits, driven one SIP at a time. Build it with :func:`build_loop`."""

    def __init__(
        self,
        spec: FusionSpec,
        params: ModelParams,
        goal_xy: tuple[float, float],
        goal_tolerance_m: float,
        timer: Timer | None = None,
        baud: int = DEFAULT_BAUD,
    ):
        self.spec = spec
        self.params = params
        self.timer: Timer = timer if timer is not None else time.perf_counter
        self.goal_tolerance_m = float(goal_tolerance_m)
        self._ctrls: list[Controller] = []
        self._prio: list[int] = []
        self._weight: list[float] = []
        self._strength: list[float] = []
        for cs in spec.controllers:
            if not cs.enabled:
                continue
            self._ctrls.append(build_controller(cs, params, goal_xy, goal_tolerance_m))
            self._prio.append(
                cs.priority if cs.priority is not None else CONTROLLERS[cs.name].default_priority
            )
            self._weight.append(float(cs.weight))
            self._strength.append(float(cs.strength))
        self._names = [c.name for c in self._ctrls]
        self._goal = (float(goal_xy[0]), float(goal_xy[1]))
        self._method = spec.method
        self._joint = spec.channels == "joint"
        self._use_prior = spec.prior == "random_walk" and spec.method in ("dif", "kf")
        # -- safety filter (issue 11): the last stage before the wire, off only explicitly --
        self.safety: SafetyGuard | None = (
            SafetyGuard(spec, params, baud) if spec.limits.safety else None
        )
        self.reset()

    # -- public API ---------------------------------------------------------------------------

    @property
    def goal(self) -> tuple[float, float]:
        """Current goal (x, y) in the odometry frame (m)."""
        return self._goal

    def set_goal(self, x: float, y: float, tolerance_m: float | None = None) -> None:
        """Change the goal (m, odometry frame) and, if given, its tolerance (m, >= 0).

        The tolerance is both the loop's stop radius (:meth:`goal_reached`) and the goal
        controller's (it proposes (0, 0) inside it); None keeps the current one. Waypoint
        sequencing is the caller's job.
        """
        if tolerance_m is not None:
            tol = float(tolerance_m)
            if not tol >= 0.0:
                raise ValueError(f"goal tolerance must be >= 0 m, got {tolerance_m!r}")
            self.goal_tolerance_m = tol
        self._goal = (float(x), float(y))
        for c in self._ctrls:
            if isinstance(c, GoalController):
                c.goal = self._goal
                c.tolerance = self.goal_tolerance_m

    def goal_reached(self, state: RobotState) -> bool:
        """True if the robot centre is within the goal tolerance (m) of the goal."""
        return math.hypot(self._goal[0] - state.x, self._goal[1] - state.y) <= self.goal_tolerance_m

    def reset(self) -> None:
        """Forget the prior, the SIP bookkeeping, counters and controller memories."""
        self._u_prev = (0.0, 0.0)
        self._p_prev = (0.0, 0.0)  # robot assumed at rest: prior (0, 0) with variance Q
        self._P_mat: np.ndarray | None = np.zeros((2, 2))
        self._last_seq: int | None = None
        self._last_t: float | None = None
        self._t0: float | None = None
        self._cycles = 0
        self._stale_total = 0
        self._missed_total = 0
        self._overruns = 0
        for c in self._ctrls:
            c.reset()
        if self.safety is not None:
            self.safety.reset()

    def step(self, state: RobotState) -> CycleRecord:
        """Run one control cycle on ``state`` (one SIP); return the command and its record."""
        t_start = self.timer()
        spec = self.spec
        cycle = spec.cycle_s

        # SIP bookkeeping
        missed = 0
        if self._last_t is None:
            dt = cycle
            self._t0 = state.t
        else:
            dt = state.t - self._last_t
            gap = state.seq - self._last_seq - 1 if self._last_seq is not None else 0
            if gap > 0:
                missed = gap
            elif dt > 1.5 * cycle:
                missed = max(1, int(round(dt / cycle)) - 1)
        self._last_t = state.t
        self._last_seq = state.seq
        if dt < 0.5 * cycle:
            dt = 0.5 * cycle
        elif dt > 1.0:
            dt = 1.0

        # fresh sonar readings
        raw = state.sonar_range
        times = state.sonar_time
        n_raw = len(raw)
        ranges: list[float | None] = [None] * SONAR_COUNT
        stale: list[int] = []
        max_age = spec.stale_sonar_s
        t_now = state.t
        for i in range(min(n_raw, SONAR_COUNT)):
            r = raw[i]
            if r is None:
                continue
            ts = times[i] if i < len(times) else None
            if ts is not None and t_now - ts > max_age:
                stale.append(i)
                continue
            ranges[i] = r

        # controllers
        props: list[Proposal] = [c.propose(state, ranges) for c in self._ctrls]

        # fusion
        prior_u = (0.0, 0.0)
        prior_info = (0.0, 0.0)
        method = self._method
        strengths: list[tuple[float, float]] | None = None
        s_total: tuple[float, float] | None = None
        if method in ("dif", "kf"):
            if self._joint:
                fu, finfo, prior_u, prior_info, p_post = self._fuse_joint(props, dt)
            else:
                fu, finfo, prior_u, prior_info, p_post = self._fuse_channels(props, dt)
        elif method == "priority":
            strengths = self._strengths(props)
            fu, finfo, s_total = self._fuse_priority(props, strengths)
            p_post = (math.inf, math.inf)
        else:
            fu, finfo = self._fuse_baseline(props)
            p_post = (math.inf, math.inf)

        # limits and goal
        v, w, active = apply_limits(
            fu[0], fu[1], ranges, spec.limits,
            self.params.max_velocity_m_s, self.params.max_rot_velocity_rad_s,
            state.bumpers_front,
        )
        # -- safety filter (issue 11): admit (v, w) or replace it by the nearest admissible --
        safety_rec: SafetyRecord | None = None
        if self.safety is not None:
            safety_rec = self.safety.filter(state, (v, w), finfo, self._u_prev)
            v, w = safety_rec.cmd
            if safety_rec.changed:
                active = (*active, "safety")
        reached = self.goal_reached(state)
        if reached:
            v, w = 0.0, 0.0
            active = (*active, "goal_reached")
        self._u_prev = (v, w)
        self._p_prev = p_post

        compute = self.timer() - t_start
        overrun = compute > spec.overrun_budget_s
        self._cycles += 1
        self._stale_total += len(stale)
        self._missed_total += missed
        self._overruns += int(overrun)

        names = self._names
        t0 = self._t0 if self._t0 is not None else state.t
        return CycleRecord(
            t=state.t - t0,
            clock_t=state.t,
            seq=state.seq,
            pose=(state.x, state.y, state.theta),
            vel=(state.v, state.omega),
            sonar=tuple(raw[i] if i < n_raw else None for i in range(SONAR_COUNT)),
            controllers={
                names[k]: ControllerRecord(
                    (p.v, p.w), (p.iv, p.iw), p.detail,
                    strengths[k] if strengths is not None else None,
                )
                for k, p in enumerate(props)
            },
            fused=FusedRecord(fu, finfo, prior_u, prior_info, s_total),
            method=method,
            cmd=(v, w),
            limits=active,
            goal=self._goal,
            goal_reached=reached,
            stale_sonars=tuple(stale),
            missed_sips=missed,
            overrun=overrun,
            compute_s=compute,
            counters=LoopCounters(
                self._cycles, self._stale_total, self._missed_total, self._overruns
            ),
            safety=safety_rec,
        )

    # -- fusion variants ----------------------------------------------------------------------

    def _q(self, dt: float) -> tuple[float, float]:
        a = self.spec.accel_v_m_s2 * dt
        b = self.spec.accel_w_rad_s2 * dt
        return a * a, b * b

    def _fuse_channels(self, props: Sequence[Proposal], dt: float):
        qv, qw = self._q(dt)
        obs_v = [(p.v, p.iv) for p in props]
        obs_w = [(p.w, p.iw) for p in props]
        out_u = [0.0, 0.0]
        out_Y = [0.0, 0.0]
        pri_u = [0.0, 0.0]
        pri_Y = [0.0, 0.0]
        p_post = [math.inf, math.inf]
        for c, (obs, q) in enumerate(((obs_v, qv), (obs_w, qw))):
            if self._use_prior:
                prior = predict_random_walk(self._u_prev[c], self._p_prev[c], q)
            else:
                prior = NO_INFO
            pri_u[c] = prior.mean
            pri_Y[c] = prior.Y
            s_info = 0.0
            for _, i in obs:
                s_info += i
            if self._method == "dif":
                post: Info = dif_fuse(prior, obs)
                Y = post.Y
                u = post.mean
            else:
                var0 = 1.0 / prior.Y if prior.Y > 0.0 else math.inf
                u, var = kf_fuse(prior.mean, var0, obs)
                Y = 1.0 / var if var > 0.0 and math.isfinite(var) else 0.0
            if s_info <= 0.0:
                u = 0.0
            out_u[c] = u
            out_Y[c] = Y
            p_post[c] = 1.0 / Y if Y > 0.0 else math.inf
        return (
            (out_u[0], out_u[1]), (out_Y[0], out_Y[1]),
            (pri_u[0], pri_u[1]), (pri_Y[0], pri_Y[1]), (p_post[0], p_post[1]),
        )

    def _fuse_joint(self, props: Sequence[Proposal], dt: float):
        if self._method == "kf" and not self._use_prior:
            # covariance form needs a finite prior: the per-channel KF handles "no prior"
            return self._fuse_channels(props, dt)
        qv, qw = self._q(dt)
        Q = np.diag([qv, qw])
        u_prev = np.array(self._u_prev, dtype=float)
        if self._use_prior:
            P_prev = np.diag(self._p_prev) if self._P_mat is None else self._P_mat
            if not np.all(np.isfinite(P_prev)):
                P_prev = np.diag([min(x, 1e12) for x in np.diag(P_prev)])
            y_pr, Y_pr = predict_random_walk_matrix(u_prev, P_prev, Q)
        else:
            y_pr, Y_pr = np.zeros(2), np.zeros((2, 2))
        obs = [(np.array([p.v, p.w]), np.diag([p.iv, p.iw])) for p in props]
        if self._method == "dif":
            u, Y, _ = dif_fuse_matrix(y_pr, Y_pr, obs)
            P = np.linalg.solve(Y, np.eye(2)) if np.all(np.diag(Y) > 0.0) else None
        else:
            P_pr = np.linalg.solve(Y_pr, np.eye(2))
            x_pr = P_pr @ y_pr
            u, P = kf_fuse_matrix(x_pr, P_pr, obs)
            Y = np.linalg.solve(P, np.eye(2))
        s_v = sum(p.iv for p in props)
        s_w = sum(p.iw for p in props)
        uu = [float(u[0]) if s_v > 0.0 else 0.0, float(u[1]) if s_w > 0.0 else 0.0]
        self._P_mat = P
        diagY = (float(Y[0, 0]), float(Y[1, 1]))
        p_post = tuple(1.0 / d if d > 0.0 else math.inf for d in diagY)
        if P is not None:
            p_post = (float(P[0, 0]), float(P[1, 1]))
        if Y_pr[0, 0] > 0.0 and Y_pr[1, 1] > 0.0:
            pu = np.linalg.solve(Y_pr, y_pr)
            prior_u = (float(pu[0]), float(pu[1]))
        else:
            prior_u = (0.0, 0.0)
        return (
            (uu[0], uu[1]), diagY, prior_u,
            (float(Y_pr[0, 0]), float(Y_pr[1, 1])), p_post,
        )

    def _strengths(self, props: Sequence[Proposal]) -> list[tuple[float, float]]:
        """Effective strength per controller and channel: configured x the controller's own."""
        out = []
        for p, cap in zip(props, self._strength, strict=True):
            sv, sw = p.strength()
            out.append((cap * sv, cap * sw))
        return out

    def _fuse_priority(self, props: Sequence[Proposal], strengths: Sequence[tuple[float, float]]):
        out = [0.0, 0.0]
        tot = [0.0, 0.0]
        for c in (0, 1):
            vals = [
                (p.v if c == 0 else p.w, p.iv if c == 0 else p.iw, pr, st[c])
                for p, pr, st in zip(props, self._prio, strengths, strict=True)
            ]
            out[c], tot[c] = baselines.priority_resolve(vals)
        return (
            (out[0], out[1]), (sum(p.iv for p in props), sum(p.iw for p in props)),
            (tot[0], tot[1]),
        )

    def _fuse_baseline(self, props: Sequence[Proposal]):
        m = self._method
        out = [0.0, 0.0]
        for c in (0, 1):
            vals_u = [p.v if c == 0 else p.w for p in props]
            vals_i = [p.iv if c == 0 else p.iw for p in props]
            if m == "switching":
                out[c] = baselines.switching(list(zip(vals_u, vals_i, self._prio, strict=True)))
            else:
                out[c] = baselines.average(list(zip(vals_u, vals_i, self._weight, strict=True)))
        return (out[0], out[1]), (sum(p.iv for p in props), sum(p.iw for p in props))


def build_loop(
    spec: FusionSpec,
    params: ModelParams,
    goal_xy: tuple[float, float],
    goal_tolerance_m: float,
    *,
    timer: Timer | None = None,
    baud: int = DEFAULT_BAUD,
) -> FusedLoop:
    """Validate ``spec`` (ValueError listing every problem) and build the loop.

    Args:
        spec: fusion configuration (see :func:`navfusion.presets.preset`).
        params: robot model (sonar poses, speed caps).
        goal_xy: goal (m) in the odometry frame.
        goal_tolerance_m: goal radius (m).
        timer: monotonic seconds for the overrun measurement (default time.perf_counter).
        baud: the link's baud (bits/s), for the safety filter's latency (default 9600).
    """
    check_spec(spec)
    if not goal_tolerance_m >= 0.0:
        raise ValueError(f"goal tolerance must be >= 0 m, got {goal_tolerance_m!r}")
    return FusedLoop(spec, params, goal_xy, goal_tolerance_m, timer=timer, baud=baud)
