"""Run a mission on a connected robot: the fused loop once per SIP, until the goal or a stop.

The loop body is exactly::

    state = robot.wait_sip()          # one SIP (p2dx.state.RobotState)
    rec = loop.step(state)            # controllers -> fusion -> hard limits
    robot.set_velocity(*rec.cmd)      # (v m/s, omega rad/s)
    log.cycle(rec.to_json())          # docs/design.md "cycle" record, flushed

Stop conditions: the last waypoint reached (``goal_reached``), the mission timeout, a stall
longer than ``limits.stall_abort_s``, no fresh front sonar reading for ``limits.blind_abort_s``
(``blind``; a ``blind`` event is logged when it starts), a collision (simulation), the link lost
without a successful reconnection, Ctrl-C, SIGTERM, SIGHUP or SIGQUIT (``interrupted``; the CLI
turns each into a KeyboardInterrupt), or any error. Every path out stops the robot
and closes the connection (``finally``), logs an ``aborted`` event with the reason when the goal
was not reached, and writes the summary.

Frames: the robot's odometry starts at (0, 0, 0) when the connection opens; the mission's start
pose places that origin in the world, so ``pose`` in the log and everything the controllers see
is odometry expressed in the world frame (start ⊕ odometry). A reconnect opens the robot again
and restarts its odometry at zero: the first SIP after it is placed at the last pose seen before
the loss (:mod:`navfusion.continuity`), a ``pose_reanchored`` event logs the bound on the motion
nobody saw, and the mission aborts (``link_lost``) when that bound, carried to the goal, is more
than the goal tolerance, so ``goal_reached`` is never claimed on an unknown pose. Units: SI
throughout.

Every stop condition and every path out of the loop (each one stops the robot) is in
:func:`run_loop` and its ``finally`` (hence its length), so that the safety review of the loop
reads one function; the stages it calls keep state and do arithmetic only: the header
(:mod:`navfusion.run_header`), the link counters and the reconnect (:mod:`navfusion.run_link`),
the CAN board (:mod:`navfusion.run_sources`), the map route (:mod:`navfusion.run_route`), and
the files, the truth and the stop-and-close at the edges (:mod:`navfusion.run_io`).
"""


from __future__ import annotations

import contextlib
import math
import operator
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

from navfusion.loop import build_loop
from navfusion.metrics import info_shares, summarize
from navfusion.mission import Mission
from navfusion.route import echo_points
from navfusion.run_header import (
    SAFETY_OFF_WARNING,
    fusion_record,
    header_record,
    model_warning,
    params_record,
    safety_header,
)
from navfusion.run_io import (
    OutputError,
    TruthFn,
    check_capture,
    open_writer,
    simulation_fields,
    stop_and_close,
    transport_options,
    with_simstat,
)
from navfusion.run_link import LINK_CHECK_S, Continuity, LinkWatch, link_errors
from navfusion.run_localise import Localisation
from navfusion.run_route import map_route, reached
from navfusion.run_sources import CameraStage, CanStage, loop_sources
from navfusion.start_pose import StartHook, place_at_start
from navfusion.telemetry import TelemetryWriter
from p2dx.conventions import wrap_angle
from p2dx.errors import LinkLost, P2dxError
from p2dx.state import RobotState

__all__ = [
    "BLIND_EVENT_CYCLES", "LINK_CHECK_S", "RECONNECT_WAIT_S", "SAFETY_OFF_WARNING", "SIP_WAIT_S",
    "EventFn", "OutputError", "ProgressFn", "RunResult", "TruthFn", "blind_sonars",
    "check_capture", "fusion_record", "header_record", "link_errors", "model_warning",
    "open_writer", "params_record", "run_loop", "run_mission", "safety_header",
    "simulation_fields", "to_world", "transport_options", "with_simstat",
]

ProgressFn = Callable[[dict[str, Any]], None]
EventFn = Callable[[str, float, str], None]

RECONNECT_WAIT_S = 10.0
"""How long the runner waits for the client to reconnect after a link loss (s); then the
mission ends ``link_lost`` (docs/missions.md, docs/reliability.md)."""

SIP_WAIT_S = 1.0
"""Longest wait for one SIP before checking the link again (s)."""

BLIND_EVENT_CYCLES = 2
"""The ``blind`` event is logged when a blind spell (no fresh front sonar reading) reaches this
many cycles: the first SIP of a run normally comes before any sonar has fired. The abort time
``limits.blind_abort_s`` counts from the spell's first cycle (the event's ``since``)."""


@dataclass(frozen=True)
class RunResult:
    """How a run ended: ``outcome`` (``goal_reached``, ``timeout``, ``collision``, ``stall``,
    ``estop``, ``blind``, ``link_lost``, ``interrupted``, ``error``), a ``reason`` sentence, the
    summary figures and the log path (None if no file was written). ``records``: the log's
    records as the file holds them (each line's JSON read back), so that a caller that wants
    them (the sweep) need not parse the file again."""

    outcome: str
    reason: str | None
    summary: dict[str, Any] | None
    log_path: str | None
    cycles: int = 0
    records: list[dict[str, Any]] | None = field(default=None, repr=False, compare=False)


_STATE_FIELDS = tuple(f.name for f in fields(RobotState))
_STATE_VALUES = operator.attrgetter(*_STATE_FIELDS)
"""Every field of a RobotState at once, in the order of its ``__init__``'s arguments, for
:func:`to_world`'s copy: ``dataclasses.replace`` costs a third more (it rebuilds the keyword
arguments), and copying slot by slot in Python as much. RobotState has no ``__post_init__``
that a positional call would run differently (tests/navfusion/test_nf_to_world.py checks)."""
_IX, _IY, _ITH = (_STATE_FIELDS.index(k) for k in ("x", "y", "theta"))


def to_world(state: RobotState, x0: float, y0: float, th0: float) -> RobotState:
    """``state`` with its odometry pose expressed in the world frame of a start pose
    (x0 m, y0 m, th0 rad)."""
    c, s = math.cos(th0), math.sin(th0)
    x, y = state.x, state.y
    vals = list(_STATE_VALUES(state))
    vals[_IX] = x0 + c * x - s * y
    vals[_IY] = y0 + s * x + c * y
    vals[_ITH] = wrap_angle(th0 + state.theta)
    return RobotState(*vals)


def blind_sonars(rec: dict[str, Any], front: Sequence[int]) -> list[int] | None:
    """The limiter's front sonars ``front`` (the ring's ``limit_front``, 2..5 on a Pioneer)
    without a fresh reading in a cycle record (``rec.to_json()``), or None if at least one of
    them has one (the robot is not blind)."""
    sonar = rec.get("sonar") or []
    stale = set(rec.get("stale_sonars") or ())
    fresh = [i for i in front if i < len(sonar) and sonar[i] is not None and i not in stale]
    return None if fresh else list(front)


class _Stop(Exception):
    def __init__(self, outcome: str, reason: str) -> None:
        super().__init__(reason)
        self.outcome = outcome
        self.reason = reason


def run_loop(
    mission: Mission,
    robot: Any,
    clock: Any,
    writer: TelemetryWriter,
    *,
    header_extra: dict[str, Any] | None = None,
    truth: TruthFn | None = None,
    progress: ProgressFn | None = None,
    on_event: EventFn | None = None,
    place: StartHook | None = None,
) -> RunResult:
    """Run ``mission`` on the connected ``robot`` (a :class:`p2dx.robot.Robot`) and log to
    ``writer``. Always stops and closes the robot and writes the summary before returning.

    Args:
        mission: the validated mission.
        robot: connected robot (motors still disabled).
        clock: the robot's clock (``now()`` in s).
        writer: the telemetry log.
        header_extra: more header fields (simulation: the world geometry, the seed).
        truth: simulation only: returns ``{"true_pose": [x, y, th], "collisions": n,
            "stalled": bool}`` after each cycle.
        progress: called once per cycle with t, waypoint, distance, v, omega, info shares.
        on_event: called for every logged event (kind, t, detail), e.g. for printing.
        place: called once before the header is written, with the robot and the mission's
            start pose (:func:`navfusion.start_pose.place_at_start`); its fields go into the
            header. None: the robot already stands at the start (the simulator builds it
            there).

    Returns:
        The :class:`RunResult`; KeyboardInterrupt is turned into ``interrupted``.
    """
    pending: deque[tuple[str, float, str]] = deque()
    t_origin = [clock.now()]

    def rel(t_clock: float) -> float:
        return t_clock - t_origin[0]

    def robot_event(e: Any) -> None:  # may run in the reader thread: only queue it
        pending.append((e.kind, rel(e.t), e.detail))

    t_logged = [0.0]  # the latest event time logged (the aborted event is never before it)
    ended = [False]  # after ``aborted`` nothing more is logged as an event

    def log_event(kind: str, t: float, detail: str = "", **fields: Any) -> None:
        if ended[0]:
            return
        t_logged[0] = max(t_logged[0], t)
        writer.event(t, kind, detail=detail, **fields)
        if on_event is not None:
            on_event(kind, t, detail)

    def drain() -> None:
        while pending:
            kind, t, detail = pending.popleft()
            if kind in ("connected", "closed"):
                continue
            log_event(kind, t, detail)

    unsubscribe: Callable[[], None] = lambda: None  # noqa: E731
    can: CanStage | None = None  # the CAN range board (docs/can.md), if the mission has one
    cam: CameraStage | None = None  # the camera (docs/flow.md), if the mission has one
    outcome, reason = "error", "the run did not start"
    cycles = 0
    failure: Exception | None = None
    wps = mission.waypoints
    x0, y0, th0 = mission.start.x, mission.start.y, mission.start.theta
    first, t = True, 0.0  # before the try: a failure while placing the robot ends the run too
    t_abort = 0.0
    cont = Continuity()  # the last pose seen and the bound on unseen motion, for a reconnect
    watch = LinkWatch(robot)
    try:
        unsubscribe = robot.on_event(robot_event)
        placed = place(robot, mission.start) if place is not None else {}
        loc = Localisation(mission, robot.params) if mission.localise == "mcl" else None
        if mission.map is not None:  # the pose the loop uses (docs/localisation.md)
            placed["localise"] = loc.header() if loc is not None else {"method": "odometry"}
        header = header_record(mission, robot, {**(header_extra or {}), **placed})
        writer.header(**header)
        if header.get("model_warning"):
            log_event("model_mismatch", 0.0, header["model_warning"])
        can = CanStage(mission, robot.params)
        cam = CameraStage(mission, clock)
        loop = build_loop(mission.fusion, robot.params, (wps[0].x, wps[0].y), wps[0].tolerance_m,
                          baud=mission.robot.baud,
                          sources=loop_sources(mission, robot.params, can, cam))
        route = map_route(mission, robot.params, log_event, lambda: t)
        robot.enable_motors()
        wp = 0
        stall_since: float | None = None
        blind_since: float | None = None
        blind_cycles = 0
        collisions0: int | None = None
        while True:
            drain()
            try:
                raw = robot.wait_sip(SIP_WAIT_S)
            except TimeoutError:
                continue
            except LinkLost as exc:
                drain()
                if not robot.wait_connected(RECONNECT_WAIT_S):
                    raise _Stop("link_lost", f"{exc}; not reconnected within "
                                f"{RECONNECT_WAIT_S:g} s") from None
                drain()
                robot.enable_motors()
                cont.reconnected()
                continue
            if first:
                t_origin[0] = raw.t
                first = False
            drain()  # what happened while waiting (a dead-man stop) goes before this cycle's
            # the robot reset its odometry at OPEN: continue from the last pose seen
            re = cont.reanchor(robot, mission, raw)
            if re is not None:
                x0, y0, th0 = re.origin
                log_event("pose_reanchored", max(rel(raw.t), t_logged[0]),  # after reconnected
                          re.detail, **re.fields)
                g = wps[-1]
                if re.at_goal_m > g.tolerance_m:
                    raise _Stop("link_lost", f"pose uncertain by up to {re.at_goal_m:.2f} m at "
                                f"the goal after the reconnect (tolerance {g.tolerance_m:g} m): "
                                "aborted rather than claim the goal on an unknown pose")
            state = to_world(raw, x0, y0, th0)
            cont.last_world = state  # odometry: what the next reconnect continues from
            # the belief: the MCL estimate (map frame) for the route and the goal tests; the
            # loop itself runs on the odometry pose, its goal carried into that frame
            belief = loc.locate(state) if loc is not None else state
            if route is not None and route.goal is None:
                route.set_goal(wps[0].x, wps[0].y, wps[0].tolerance_m, (belief.x, belief.y))
            # waypoint switching: an intermediate waypoint counts as reached before the step
            while wp < len(wps) - 1 and reached(loop, route, belief, wps[wp],
                                                 loc.tolerance if loc is not None else None):
                log_event("goal_reached", rel(raw.t), f"waypoint {wp + 1} of {len(wps)}",
                          index=wp, final=False, x=wps[wp].x, y=wps[wp].y)
                wp += 1
                loop.set_goal(wps[wp].x, wps[wp].y, wps[wp].tolerance_m)
                if route is not None:
                    route.set_goal(wps[wp].x, wps[wp].y, wps[wp].tolerance_m,
                                   (belief.x, belief.y), t)
            carrot = None
            if route is not None:  # the goal controller steers to the carrot on the path
                carrot = route.target(belief.x, belief.y)
                cx, cy, ctol = carrot
                if loc is not None:
                    cx, cy, ctol = *loc.to_odom(cx, cy), loc.tolerance(ctol)
                loop.set_goal(cx, cy, ctol)
            rec = loop.step(state)
            if route is not None:
                echoes = echo_points(rec.observations)
                route.observe(belief.x, belief.y, rec.t,
                              loc.to_map(echoes) if loc is not None else echoes)
            t = rec.t
            robot.set_velocity(*rec.cmd)
            cont.last_cmd = (rec.cmd.v, rec.cmd.omega)
            extra: dict[str, Any] = {"waypoint": wp, **can.cycle(rec, log_event, rel),
                                     **(loc.fields() if loc is not None else {}),
                                     **cam.cycle(rec, log_event, rel)}
            tr = truth() if truth is not None else None
            if tr is not None and "true_pose" in tr:
                extra["true_pose"] = tr["true_pose"]
            # the record as the log holds it, built at once where it can be (the same line)
            stored = rec.stored_json(extra) if loc is None else None
            if stored is not None:
                rec_json = writer.write_read_back(stored)
            else:
                rec_json = rec.to_json()
                if loc is not None and carrot is not None:  # the log's pose: the belief
                    rec_json.update(pose=[belief.x, belief.y, belief.theta],
                                    goal=list(carrot[:2]))
                writer.cycle(rec_json, **extra)
            if rec.safety is not None and rec.safety.recovery_event is not None:
                _recovery_event(log_event, t, rec.safety)
            cycles += 1
            link = watch.check(rel(raw.t))
            if link is not None:
                log_event("link_errors", rel(raw.t), link[0], **link[1])
            if progress is not None:
                g = wps[wp]
                progress({
                    "t": t, "waypoint": wp, "waypoints": len(wps),
                    "distance_m": math.hypot(g.x - belief.x, g.y - belief.y),
                    "v": rec.cmd.v, "omega": rec.cmd.omega, "shares": info_shares(rec_json),
                })
            if rec.goal_reached:
                robot.stop()
                more = {"pose_uncertainty_m": cont.pose_unc_m} if cont.pose_unc_m else {}
                log_event("goal_reached", t, f"goal ({wps[wp].x:g}, {wps[wp].y:g}) reached",
                          index=wp, final=True, x=wps[wp].x, y=wps[wp].y, **more)
                outcome, reason = "goal_reached", None
                break
            if tr is not None and "collisions" in tr:
                n = int(tr["collisions"])
                if collisions0 is None:
                    collisions0 = n
                elif n > collisions0:
                    log_event("collision", t, "the robot touched an obstacle",
                              true_pose=tr.get("true_pose"))
                    raise _Stop("collision", f"collision at t = {t:.1f} s")
            if state.estop:
                log_event("estop", t, "the robot reports its emergency stop engaged")
                raise _Stop("estop", "the robot's emergency stop is engaged")
            if state.stalled:
                stall_since = t if stall_since is None else stall_since
                if t - stall_since >= mission.limits.stall_abort_s:
                    log_event("stall", t, "the wheels report a stall")
                    raise _Stop("stall", f"wheels stalled for {t - stall_since:.1f} s")
            else:
                stall_since = None
            blind = blind_sonars(rec_json, loop.ring.limit_front)
            if blind is None:
                blind_since, blind_cycles = None, 0
            else:
                blind_since = t if blind_since is None else blind_since
                blind_cycles += 1
                if blind_cycles == BLIND_EVENT_CYCLES:
                    log_event("blind", t, f"no fresh front sonar reading since t = "
                              f"{blind_since:.1f} s: speed capped at "
                              f"{mission.limits.blind_speed_m_s:g} m/s",
                              stale_sonars=blind, since=blind_since)
                if t - blind_since >= mission.limits.blind_abort_s:
                    raise _Stop("blind", f"no fresh front sonar reading (sonars "
                                f"{', '.join(map(str, blind))}) for {t - blind_since:.1f} s")
            if t >= mission.limits.timeout_s:
                raise _Stop("timeout", f"goal not reached within {mission.limits.timeout_s:g} s")
    except _Stop as stop:
        outcome, reason = stop.outcome, stop.reason
    except KeyboardInterrupt as exc:
        # the CLI's signal handler says which signal it was ("SIGINT", "SIGTERM", "SIGHUP")
        sig = exc.args[0] if exc.args and isinstance(exc.args[0], str) else None
        outcome, reason = "interrupted", sig or "Ctrl-C"
    except LinkLost as exc:
        outcome, reason = "link_lost", str(exc)
    except P2dxError as exc:
        outcome, reason = "error", str(exc)
    except Exception as exc:  # a bug: stop, log, summarise, then let it propagate
        outcome, reason, failure = "error", f"{type(exc).__name__}: {exc}", exc
    finally:
        t_abort = rel(clock.now()) if not first else 0.0  # the loop ended now
        stop_and_close(robot)
        unsubscribe()
        if can is not None:
            can.close()
        if cam is not None:
            cam.close()
    try:
        drain()
        if outcome != "goal_reached":
            # the time the run ended, never before anything already in the log
            log_event("aborted", max(t_abort, t, t_logged[0]), reason or outcome,
                      reason=outcome)
            ended[0] = True
        summary = summarize(writer.records)
        writer.summary(summary)
    finally:
        writer.close()
    if failure is not None:
        raise failure
    return RunResult(outcome, reason, summary, str(writer.path) if writer.path else None, cycles,
                     writer.records if writer.keep else None)


def _recovery_event(log_event: Callable[..., None], t: float, rec: Any) -> None:
    """A ``recovery`` event when the safety escape starts, ``recovered`` when it ends
    (docs/safety.md "Escape")."""
    if rec.recovery_event == "recovery":
        log_event("recovery", t,
                  f"held by the safety filter or the stop distance: escaping ({rec.recovery})",
                  state=rec.recovery)
    else:
        log_event("recovered", t, "the escape ended: the fusion drives again")


def run_mission(
    mission: Mission,
    *,
    progress: ProgressFn | None = None,
    on_event: EventFn | None = None,
    connect_kwargs: dict[str, Any] | None = None,
    header_extra: dict[str, Any] | None = None,
    place: StartHook | None = place_at_start,
) -> RunResult:
    """Connect to the mission's robot in real time and run the mission.

    Every port goes through :meth:`p2dx.robot.Robot.connect`: a device, ``socket://``, a pty
    from ``navfusion mock --pty``, or a registered transport such as the mock (``mock``,
    ``mock://?profile=mobilesim``), which gets the mission's world, seed and start pose as
    :func:`transport_options`. A transport that can tell the truth
    (:class:`p2dx.transport_base.SimulatedTransport`) adds it to the log. The log and capture
    files are opened (checked) first, so an unwritable path fails before a byte is sent to the
    robot. ``header_extra`` adds fields to the log header (the CLI: where the port came from).
    ``place`` puts the robot at the mission's start pose first (default
    :func:`navfusion.start_pose.place_at_start`: SIM_SET_POSE on a simulator, SETO on a real
    robot); on a simulator the log's ``true_pose`` then comes from its SIMSTAT packets.

    Raises:
        OutputError: the log or capture file cannot be written (nothing was connected).
        TransportError, SyncError: the robot could not be reached (nothing moved).
    """
    from p2dx.clock import MonotonicClock
    from p2dx.robot import Robot

    clock = MonotonicClock()
    kw = dict(connect_kwargs or {})
    check_capture(mission.capture)
    log_existed = bool(mission.log) and Path(str(mission.log)).exists()
    made_dir = bool(mission.log) and not Path(str(mission.log)).parent.exists()
    writer = open_writer(mission)
    try:
        robot = Robot.connect(mission.robot.port, mission.robot.baud,
                              model=mission.robot.forced_model,
                              clock=clock, capture=mission.capture,
                              transport_options=transport_options(mission), **kw)
    except BaseException:
        writer.close()
        if writer.path is not None and not log_existed:  # leave no empty log behind
            writer.path.unlink(missing_ok=True)
            if made_dir:  # nor the folder made for it (./runs/ of a run that never started)
                with contextlib.suppress(OSError):
                    writer.path.parent.rmdir()
        raise
    truth, extra = simulation_fields(robot)
    truth = with_simstat(robot, truth)
    extra.update(header_extra or {})
    try:
        return run_loop(mission, robot, clock, writer, header_extra=extra, truth=truth,
                        progress=progress, on_event=on_event, place=place)
    except BaseException:  # run_loop stops and closes on every path; this covers its first line
        stop_and_close(robot)
        writer.close()
        raise
