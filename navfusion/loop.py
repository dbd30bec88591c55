"""The fused control loop: one :meth:`FusedLoop.step` per SIP (never on its own timer).

The driver does only::

    loop = build_loop(spec, params, goal_xy=(15.0, 5.0), goal_tolerance_m=0.2)
    while True:
        state = robot.wait_for_sip()          # a p2dx.state.RobotState
        rec = loop.step(state)                # observations -> controllers -> fusion -> limits
        robot.set_velocity(*rec.cmd)          # (v m/s, omega rad/s)
        log.write(rec.to_json())              # docs/design.md "cycle" record

Each step: ask every observation source (:mod:`navfusion.observations`; the sonar ring marks
readings older than ``spec.stale_sonar_s`` stale), count missed SIPs (seq gap, or a time gap >
1.5 cycles), run every controller on the state and the observation bundle, fuse with the
method's :class:`~navfusion.fusers.Fuser`, form the final command in :meth:`FusedLoop._command`
(hard limits of :mod:`navfusion.limits`, then the goal stop), and measure the compute time with
the injectable ``timer`` (overrun = longer than ``spec.overrun_budget_s``).

Here only the orchestration: records are :mod:`navfusion.records`, fusion methods
:mod:`navfusion.fusers`, controllers :mod:`navfusion.controllers`.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

from navfusion.context_tracker import ContextTracker
from navfusion.controllers import CONTROLLERS, Controller, Proposal, build_controller
from navfusion.fusers import METHODS, Fuser
from navfusion.laws import LAWS
from navfusion.limits import apply_limits
from navfusion.observations import Observations, ObservationSource, collect
from navfusion.records import ControllerRecord, CycleRecord, FusedRecord, LoopCounters, Twist
from navfusion.registry import BuildContext, Member
from navfusion.safety.guard import DEFAULT_BAUD, SafetyGuard, SafetyRecord
from navfusion.sonar import SonarObservation, SonarRing, SonarSource
from navfusion.spec import FusionSpec
from navfusion.validate import check_spec
from p2dx.params import ModelParams
from p2dx.state import RobotState

Timer = Callable[[], float]

__all__ = [  # the records stay importable from here, where they were first defined
    "ControllerRecord", "CycleRecord", "FusedLoop", "FusedRecord", "LoopCounters", "Timer",
    "Twist", "build_loop",
]


class FusedLoop:
    """Observations + controllers + fusion + limits, driven one SIP at a time. Build it with
    :func:`build_loop`."""

    def __init__(
        self,
        spec: FusionSpec,
        params: ModelParams,
        goal_xy: tuple[float, float],
        goal_tolerance_m: float,
        timer: Timer | None = None,
        sources: tuple[ObservationSource, ...] | None = None,
        baud: int = DEFAULT_BAUD,
    ):
        self.spec = spec
        self.params = params
        self.timer: Timer = timer if timer is not None else time.perf_counter
        self.goal_tolerance_m = float(goal_tolerance_m)
        self.ring = SonarRing.from_params(params)
        self.sources: tuple[ObservationSource, ...] = (
            sources if sources is not None else (SonarSource(self.ring, spec.stale_sonar_s),)
        )
        self._goal = (float(goal_xy[0]), float(goal_xy[1]))
        # the last stage before the wire (docs/safety.md); off only explicitly. Built first:
        # its echo memory is shared with the controllers that centre on echoes
        self.safety: SafetyGuard | None = (
            SafetyGuard(spec, params, baud) if spec.limits.safety else None
        )
        ctx = BuildContext(params, self.ring, self._goal, self.goal_tolerance_m,
                           *((self.safety.memory, self.safety.extra_memories)
                             if self.safety is not None else ()))
        self._ctrls: list[Controller] = []
        members: list[Member] = []
        for cs in spec.controllers:
            if not cs.enabled:
                continue
            self._ctrls.append(build_controller(cs, ctx))
            prio = cs.priority if cs.priority is not None else CONTROLLERS[cs.name].default_priority
            members.append(Member(cs.name, prio, float(cs.weight), float(cs.strength)))
        self._names = [c.name for c in self._ctrls]
        # the situation for context-aware laws (docs/fusion.md §4.1), built only if one is used
        self._context: ContextTracker | None = (
            ContextTracker(self.ring)
            if any(cs.enabled and getattr(LAWS.get(cs.law.name), "context", False)
                   for cs in spec.controllers)
            else None
        )
        self._method = spec.method
        self._fuser: Fuser = METHODS[spec.method].build(spec, tuple(members))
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
            set_goal = getattr(c, "set_goal", None)
            if set_goal is not None:
                set_goal(self._goal, self.goal_tolerance_m)

    def goal_reached(self, state: RobotState) -> bool:
        """True if the robot centre is within the goal tolerance (m) of the goal."""
        return math.hypot(self._goal[0] - state.x, self._goal[1] - state.y) <= self.goal_tolerance_m

    def reset(self) -> None:
        """Forget the prior, the SIP bookkeeping, counters, sources' and controllers' memories."""
        self._fuser.reset()
        self._last_seq: int | None = None
        self._last_t: float | None = None
        self._t0: float | None = None
        self._cycles = 0
        self._stale_total = 0
        self._missed_total = 0
        self._overruns = 0
        for s in self.sources:
            s.reset()
        for c in self._ctrls:
            c.reset()
        if self._context is not None:
            self._context.reset()
        self._sent_prev = Twist(0.0, 0.0)
        if self.safety is not None:
            self.safety.reset()

    def step(self, state: RobotState) -> CycleRecord:
        """Run one control cycle on ``state`` (one SIP); return the command and its record."""
        t_start = self.timer()
        missed, dt = self._sip_gap(state)
        obs = collect(self.sources, state)
        if self._context is not None:  # built directly: _replace costs three times as much
            obs = Observations(obs.t, obs.items, obs.sonar,
                               self._context.update(state, obs, self._goal))
        props: list[Proposal] = [c.propose(state, obs) for c in self._ctrls]
        fused, strengths = self._fuser.fuse(props, dt)
        cmd, active, reached, safety_rec = self._command(fused.u, fused.info, obs, state,
                                                         _aim(props, self._goal))
        self._fuser.sent(cmd)
        self._sent_prev = cmd

        sonar = obs.sonar
        stale = sonar.stale_indices if sonar is not None else ()
        compute = self.timer() - t_start
        overrun = compute > self.spec.overrun_budget_s
        self._cycles += 1
        self._stale_total += len(stale)
        self._missed_total += missed
        self._overruns += int(overrun)

        names = self._names
        t0 = self._t0 if self._t0 is not None else state.t
        # positional, in the record's field order (named beside): a keyword call of a named
        # tuple this wide costs three times as much, once per cycle
        return CycleRecord(
            state.t - t0,  # t
            state.t,  # clock_t
            state.seq,  # seq
            (state.x, state.y, state.theta),  # pose
            Twist(state.v, state.omega),  # vel
            tuple(sonar.ranges) if sonar is not None else (),  # sonar
            {  # controllers
                names[k]: ControllerRecord(
                    (p.v, p.omega), (p.info_v, p.info_omega), p.detail,
                    strengths[k] if strengths is not None else None,
                )
                for k, p in enumerate(props)
            },
            fused,  # fused
            self._method,  # method
            cmd,  # cmd
            active,  # limits
            self._goal,  # goal
            reached,  # goal_reached
            stale,  # stale_sonars
            missed,  # missed_sips
            overrun,  # overrun
            compute,  # compute_s
            LoopCounters(self._cycles, self._stale_total, self._missed_total,
                         self._overruns),  # counters
            obs,  # observations
            safety_rec,  # safety
        )

    # -- the stages ---------------------------------------------------------------------------

    def _sip_gap(self, state: RobotState) -> tuple[int, float]:
        """(SIPs missed just before ``state``, SIP interval dt clipped to [cycle/2, 1 s])."""
        cycle = self.spec.cycle_s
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
        return missed, dt

    def _command(
        self, u: tuple[float, float], info: tuple[float, float], obs: Observations,
        state: RobotState, aim: tuple[float, float] | None = None,
    ) -> tuple[Twist, tuple[str, ...], bool, SafetyRecord | None]:
        """The one place the final command is formed from the fused ``u`` (v m/s, omega
        rad/s) and its information ``info`` ((m/s)^-2, (rad/s)^-2): hard limits, the safety
        filter (which bends the command in the information's own metric), then the goal stop.
        Returns (command, limits that acted, goal reached, the safety filter's record or None
        when it is off)."""
        v, omega, active = apply_limits(
            u[0], u[1], obs, self.spec.limits,
            self.params.max_velocity_m_s, self.params.max_rot_velocity_rad_s,
            state.bumpers_front,
        )
        safety_rec: SafetyRecord | None = None
        if self.safety is not None:
            # other range-sensor groups (the CAN board) feed the guard their echoes
            # (the sonar ring's own observation has none: a named tuple without the field,
            # skipped by type, as a failed getattr costs an exception each cycle)
            extra = [e for o in obs.items.values() if type(o) is not SonarObservation
                     and (e := getattr(o, "echoes", None)) is not None]
            # the stop distance holding a robot that wants forward is a hold like a refusal:
            # without this the escape never starts where avoid and planner cancel in front
            # of a wall (docs/safety.md "Escape")
            stopped = "stop" in active and u[0] > 0.0
            safety_rec = self.safety.filter(state, (v, omega), info, self._sent_prev, extra,
                                            aim, stopped)
            v, omega = safety_rec.cmd
            if safety_rec.recovery not in (None, "idle"):
                active = (*active, "recovery")
            if safety_rec.changed:
                active = (*active, "safety")
        reached = self.goal_reached(state)
        if reached:
            v, omega = 0.0, 0.0
            active = (*active, "goal_reached")
        return Twist(v, omega), active, reached, safety_rec


def _aim(props: list[Proposal], goal: tuple[float, float]) -> tuple[float, float]:
    """Where the plan leads next (m): a controller's ``carrot`` (the planner's), else the
    goal; the safety escape turns toward it (docs/safety.md "Escape")."""
    for p in props:
        c = (p.detail or {}).get("carrot")
        if c is not None:
            return float(c[0]), float(c[1])
    return goal


def build_loop(
    spec: FusionSpec,
    params: ModelParams,
    goal_xy: tuple[float, float],
    goal_tolerance_m: float,
    *,
    timer: Timer | None = None,
    sources: tuple[ObservationSource, ...] | None = None,
    baud: int = DEFAULT_BAUD,
) -> FusedLoop:
    """Validate ``spec`` (ValueError listing every problem) and build the loop.

    Args:
        spec: fusion configuration (see :func:`navfusion.presets.preset`).
        params: robot model (sonar poses, speed caps).
        goal_xy: goal (m) in the odometry frame.
        goal_tolerance_m: goal radius (m).
        timer: monotonic seconds for the overrun measurement (default time.perf_counter).
        sources: the observation sources, asked in this order every cycle (default: the
            model's sonar ring, stale after ``spec.stale_sonar_s``).
        baud: the link's baud (bits/s), for the safety filter's latency (default 9600).
    """
    check_spec(spec)
    if not goal_tolerance_m >= 0.0:
        raise ValueError(f"goal tolerance must be >= 0 m, got {goal_tolerance_m!r}")
    return FusedLoop(
        spec, params, goal_xy, goal_tolerance_m, timer=timer, sources=sources, baud=baud
    )
