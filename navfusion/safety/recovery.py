"""Escape when the safety filter holds the robot: back off along the recorded path, then turn
toward the plan (a pure state machine; m, s, rad, m/s, rad/s).

Beside a post or a door jamb the admissible-command filter (:mod:`navfusion.safety.admissible`)
can refuse every forward command the fusion proposes; standing still stays admissible, so the
robot would stand until the mission's timeout. This module proposes the way out; the filter
still checks every command it proposes (reverse arcs against the rear sonars' echoes and the
rear of the footprint, spins against the swinging corners), so it never weakens the guarantee of
docs/safety.md: it only changes what the filter is asked.

States (docs/safety.md "Escape"):

* ``idle``: the fusion drives. Each cycle the robot is *held* (the filter changed the command,
  or the loop's stop distance zeroed a forward fused speed, and the robot stands: measured
  abs(v) < :attr:`RecoveryParams.still_v`, abs(w) < :attr:`RecoveryParams.still_w`) extends a
  hold; after ``after_s`` of it -> ``back_off``
  (the event ``recovery``).
* ``back_off``: reverse at ``speed`` along the recorded path (the rear steered toward the
  trail point ``backoff_m`` of path behind), until ``backoff_m`` from where it started, or the
  filter refused the reverse for ``refused_s`` (nothing behind is admissible), or ``phase_s``
  passed -> ``rotate``. Without ``allow_reverse`` it is skipped.
* ``rotate``: turn in place toward the plan's aim point (the planner's carrot, else the goal)
  at ``turn_rate``, until the fused command is admissible moving forward (the plan's way is
  open), or the heading is within ``aligned`` of the aim, or the spin was refused for
  ``refused_s``, or ``phase_s`` passed -> ``idle``.

Each new hold within ``escalate_s`` of the previous recovery's end backs off one ``backoff_m``
further (up to ``max_backoff_m``): the same spot twice means the first way out was too short.

:func:`step` is the whole machine: (memory, inputs, parameters) -> (memory, proposal, event).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import NamedTuple

from p2dx.conventions import wrap_angle

IDLE, BACK_OFF, ROTATE = "idle", "back_off", "rotate"
STATES: tuple[str, ...] = (IDLE, BACK_OFF, ROTATE)


@dataclass(frozen=True, slots=True)
class RecoveryParams:
    """Parameters of the escape (SI units).

    Attributes:
        enabled: run the state machine at all (False: always ``idle``).
        allow_reverse: ``back_off`` may be proposed (the filter must allow v < 0 too).
        after_s: hold (s) that starts a recovery.
        backoff_m: path (m) to back off along the recorded path.
        max_backoff_m: longest back-off after escalation (m).
        speed: reverse speed (m/s, > 0).
        turn_rate: spin rate toward the aim (rad/s, > 0).
        k_w: heading gain while reversing (rad/s per rad).
        aligned: heading error to the aim (rad) that ends ``rotate``.
        refused_s: a phase whose command the filter keeps refusing (robot still) ends after
            this (s).
        phase_s: longest time (s) in ``back_off`` or ``rotate``.
        escalate_s: a hold starting within this (s) of the last recovery's end escalates.
        still_v, still_w: the robot counts as standing below these (m/s, rad/s).
        trail_step: spacing of the recorded path (m); trail_len: its points (bounded memory).
    """

    enabled: bool = True
    allow_reverse: bool = True
    after_s: float = 3.0
    backoff_m: float = 0.3
    max_backoff_m: float = 0.9
    speed: float = 0.15
    turn_rate: float = 0.6
    k_w: float = 1.5
    aligned: float = math.radians(20.0)
    refused_s: float = 1.5
    phase_s: float = 10.0
    escalate_s: float = 15.0
    still_v: float = 0.03
    still_w: float = 0.15
    trail_step: float = 0.05
    trail_len: int = 40


class RecoveryInput(NamedTuple):
    """What the machine sees each cycle (odometry frame, SI units; immutable, a named tuple:
    built every cycle, it costs a fifth of a frozen dataclass).

    Attributes:
        t: robot clock (s).
        pose: (x, y, theta) (m, m, rad).
        vel: measured (v, w) (m/s, rad/s).
        held: the filter changed last cycle's command (it was not what was asked).
        fused_forward_ok: the fused command is admissible unchanged and moves forward.
        aim: the point the plan leads to next (the planner's carrot, else the goal), m.
    """

    t: float
    pose: tuple[float, float, float]
    vel: tuple[float, float]
    held: bool
    fused_forward_ok: bool
    aim: tuple[float, float]


@dataclass(frozen=True, slots=True)
class RecoveryMemory:
    """The machine's state: ``state`` (one of :data:`STATES`), ``since`` (s, when it began),
    ``hold_since`` (s, start of the current hold or None), ``start`` (x, y where the phase
    began), ``refused_since`` (s or None), ``trail`` (recorded positions, newest last),
    ``count`` (recoveries started), ``last_end`` (s, when the last one ended), ``backoff``
    (m, this recovery's back-off)."""

    state: str = IDLE
    since: float = 0.0
    hold_since: float | None = None
    start: tuple[float, float] = (0.0, 0.0)
    refused_since: float | None = None
    trail: tuple[tuple[float, float], ...] = ()
    count: int = 0
    last_end: float | None = None
    backoff: float = 0.0


def record_trail(trail: tuple[tuple[float, float], ...], xy: tuple[float, float],
                 p: RecoveryParams) -> tuple[tuple[float, float], ...]:
    """The trail with ``xy`` (m) appended if it is ``trail_step`` from the newest point,
    keeping the newest ``trail_len``."""
    if trail and math.hypot(xy[0] - trail[-1][0], xy[1] - trail[-1][1]) < p.trail_step - 1e-9:
        return trail
    return (*trail, xy)[-p.trail_len:]


def back_target(trail: tuple[tuple[float, float], ...], xy: tuple[float, float],
                dist: float) -> tuple[float, float] | None:
    """The trail point ``dist`` (m) of path behind ``xy`` (the oldest if the trail is
    shorter), or None without a trail point at least a trail step away."""
    acc, prev = 0.0, xy
    best = None
    for q in reversed(trail):
        acc += math.hypot(q[0] - prev[0], q[1] - prev[1])
        prev = q
        if math.hypot(q[0] - xy[0], q[1] - xy[1]) > 0.02:
            best = q
        if acc >= dist - 1e-9 and best is not None:
            break
    return best


def reverse_command(pose: tuple[float, float, float], target: tuple[float, float] | None,
                    p: RecoveryParams) -> tuple[float, float]:
    """(v < 0, w) backing the rear toward ``target`` (m): w steers the rear's heading
    (theta + pi) toward it, w = k_w x error; straight back without a target."""
    if target is None:
        return -p.speed, 0.0
    rear = pose[2] + math.pi
    err = wrap_angle(math.atan2(target[1] - pose[1], target[0] - pose[0]) - rear)
    w = max(-p.turn_rate, min(p.turn_rate, p.k_w * err))
    # a target far off the rear's line: turn more, reverse less (as the goal law does forward)
    return -p.speed * max(math.cos(err), 0.0), w


def aim_error(pose: tuple[float, float, float], aim: tuple[float, float]) -> float:
    """Bearing of ``aim`` (m) off the heading (rad, in (-pi, pi])."""
    return wrap_angle(math.atan2(aim[1] - pose[1], aim[0] - pose[0]) - pose[2])


def step(mem: RecoveryMemory, inp: RecoveryInput, p: RecoveryParams
         ) -> tuple[RecoveryMemory, tuple[float, float] | None, str | None]:
    """One cycle of the machine.

    Returns (new memory, the command to ask the filter for instead of the fused one, or None
    to leave the fused one, and an event: ``recovery`` when one starts, ``recovered`` when one
    ends, else None)."""
    xy = (inp.pose[0], inp.pose[1])
    if not p.enabled:
        return mem, None, None
    standing = abs(inp.vel[0]) < p.still_v and abs(inp.vel[1]) < p.still_w
    if mem.state == IDLE:
        trail = record_trail(mem.trail, xy, p)
        if not (inp.held and standing):
            if trail is mem.trail and mem.hold_since is None:
                return mem, None, None  # unchanged (the common cycle: no copy)
            # replace(mem, trail=trail, hold_since=None), built directly: every cycle the
            # robot moves a trail step, and replace() costs several times the constructor
            return RecoveryMemory(mem.state, mem.since, None, mem.start, mem.refused_since,
                                  trail, mem.count, mem.last_end, mem.backoff), None, None
        hold_since = mem.hold_since if mem.hold_since is not None else inp.t
        if inp.t - hold_since < p.after_s:
            return replace(mem, trail=trail, hold_since=hold_since), None, None
        again = mem.last_end is not None and hold_since - mem.last_end <= p.escalate_s
        backoff = min(mem.backoff + p.backoff_m, p.max_backoff_m) if again else p.backoff_m
        first = BACK_OFF if p.allow_reverse else ROTATE
        new = replace(mem, state=first, since=inp.t, hold_since=None, start=xy,
                      refused_since=None, trail=trail, count=mem.count + 1, backoff=backoff)
        return new, _propose(new, inp, p), "recovery"

    refused = inp.held and standing
    refused_since = (mem.refused_since if mem.refused_since is not None else inp.t) \
        if refused else None
    too_long = inp.t - mem.since >= p.phase_s
    stuck = refused_since is not None and inp.t - refused_since >= p.refused_s
    if mem.state == BACK_OFF:
        done = math.hypot(xy[0] - mem.start[0], xy[1] - mem.start[1]) >= mem.backoff
        if done or stuck or too_long:
            new = replace(mem, state=ROTATE, since=inp.t, start=xy, refused_since=None)
            return _after_rotate_check(new, inp, p)
        new = replace(mem, refused_since=refused_since)
        return new, _propose(new, inp, p), None
    # ROTATE
    new = replace(mem, refused_since=refused_since)
    if stuck or too_long:
        return _end(new, inp), None, "recovered"
    return _after_rotate_check(new, inp, p)


def _after_rotate_check(mem: RecoveryMemory, inp: RecoveryInput, p: RecoveryParams
                        ) -> tuple[RecoveryMemory, tuple[float, float] | None, str | None]:
    """In ``rotate``: the plan's way open or the heading aligned ends the recovery."""
    if inp.fused_forward_ok or abs(aim_error(inp.pose, inp.aim)) <= p.aligned:
        return _end(mem, inp), None, "recovered"
    return mem, _propose(mem, inp, p), None


def _end(mem: RecoveryMemory, inp: RecoveryInput) -> RecoveryMemory:
    # the trail restarts here: backing off again retraces the way that led out, not in
    return replace(mem, state=IDLE, since=inp.t, hold_since=None, refused_since=None,
                   last_end=inp.t, trail=((inp.pose[0], inp.pose[1]),))


def _propose(mem: RecoveryMemory, inp: RecoveryInput, p: RecoveryParams
             ) -> tuple[float, float] | None:
    if mem.state == BACK_OFF:
        return reverse_command(inp.pose, back_target(mem.trail, mem.start, mem.backoff), p)
    if mem.state == ROTATE:
        return 0.0, math.copysign(p.turn_rate, aim_error(inp.pose, inp.aim))
    return None
