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

Why one module of this length: every stop condition and every path out of the loop (each one
stops the robot) is in :func:`run_loop` and its ``finally``, so that the safety review of the
loop reads one function rather than a call graph.
"""

from __future__ import annotations

import contextlib
import logging
import math
import time
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from navfusion.continuity import gap_motion_s, gap_uncertainty, position_bound_at, reanchor
from navfusion.loop import build_loop
from navfusion.metrics import info_shares, summarize
from navfusion.mission import Mission
from navfusion.route import Route, echo_points, route_for_map
from navfusion.sonar import SonarRing, SonarSource
from navfusion.start_pose import StartHook, place_at_start, simstat_truth
from navfusion.telemetry import TelemetryWriter
from p2dx.conventions import wrap_angle
from p2dx.errors import LinkLost, P2dxError
from p2dx.footprint import footprint
from p2dx.state import RobotState

log = logging.getLogger("navfusion.runner")

ProgressFn = Callable[[dict[str, Any]], None]
EventFn = Callable[[str, float, str], None]
TruthFn = Callable[[], dict[str, Any]]

RECONNECT_WAIT_S = 10.0
"""How long the runner waits for the client to reconnect after a link loss (s); then the
mission ends ``link_lost`` (docs/missions.md, docs/reliability.md)."""

SIP_WAIT_S = 1.0
"""Longest wait for one SIP before checking the link again (s)."""

LINK_CHECK_S = 1.0
"""How often (s) the runner reads the link counters; new checksum errors, garbage bytes or
unexpected packets or missed SIPs since the last look give one ``link_errors`` event
(corruption, a short stall, an echo or a babbling device is then named in the log, at most once
per period)."""

_LINK_COUNTERS = (("checksum_errors", "corrupted packets"), ("garbage_bytes", "garbage bytes"),
                  ("other_packets", "unexpected packets"), ("sips_missed", "SIPs missed"))


def link_errors(before: dict[str, float], now: dict[str, float]) -> str | None:
    """A sentence naming what the link counters (``LinkStats.as_dict()``) gained between two
    looks, or None if nothing did."""
    parts = [f"{int(now.get(k, 0) - before.get(k, 0))} {what}" for k, what in _LINK_COUNTERS
             if now.get(k, 0) > before.get(k, 0)]
    return ", ".join(parts) if parts else None


BLIND_EVENT_CYCLES = 2
"""The ``blind`` event is logged when a blind spell (no fresh front sonar reading) reaches this
many cycles: the first SIP of a run normally comes before any sonar has fired. The abort time
``limits.blind_abort_s`` counts from the spell's first cycle (the event's ``since``)."""


@dataclass(frozen=True)
class RunResult:
    """How a run ended: ``outcome`` (``goal_reached``, ``timeout``, ``collision``, ``stall``,
    ``estop``, ``blind``, ``link_lost``, ``interrupted``, ``error``), a ``reason`` sentence, the
    summary figures and the log path (None if no file was written)."""

    outcome: str
    reason: str | None
    summary: dict[str, Any] | None
    log_path: str | None
    cycles: int = 0


def to_world(state: RobotState, x0: float, y0: float, th0: float) -> RobotState:
    """``state`` with its odometry pose expressed in the world frame of a start pose
    (x0 m, y0 m, th0 rad)."""
    c, s = math.cos(th0), math.sin(th0)
    return replace(
        state,
        x=x0 + c * state.x - s * state.y,
        y=y0 + s * state.x + c * state.y,
        theta=wrap_angle(th0 + state.theta),
    )


def params_record(params: Any) -> dict[str, Any]:
    """The model parameters the log needs (SI): radius, size, speed caps, sonar poses."""
    return {
        "model": params.name,
        "robot_radius_m": params.robot_radius_m,
        "robot_width_m": params.robot_width_m,
        "robot_length_m": params.robot_length_m,
        "footprint": footprint(params).to_list(),
        "max_velocity_m_s": params.max_velocity_m_s,
        "max_rot_velocity_rad_s": params.max_rot_velocity_rad_s,
        "sonar_poses": [[p.x_m, p.y_m, p.heading_rad] for p in params.sonar_poses],
    }


def fusion_record(mission: Mission) -> dict[str, Any]:
    """The fusion configuration as the header shows it."""
    f = mission.data.get("fusion") or {}
    return {
        "method": mission.fusion.method,
        "preset": mission.preset,
        "prior": mission.fusion.prior,
        "controllers": f.get("controllers", {}),
    }


SAFETY_OFF_WARNING = (
    "WARNING: the safety filter is switched off (limits.safety: false / --no-safety): "
    "nothing vetoes a command that leads to a collision"
)


def safety_header(mission: Mission) -> dict[str, Any]:
    """The safety filter's state and parameters for the log header (docs/safety.md)."""
    lim = mission.fusion.limits
    if not lim.safety:
        return {"state": "off", "warning": SAFETY_OFF_WARNING}
    return {
        "state": "on", "margin_m": lim.safety_margin_m, "host_latency_s": lim.safety_latency_s,
        "decel_m_s2": lim.safety_decel_m_s2, "rot_decel_rad_s2": lim.safety_rot_decel_rad_s2,
        "silent_s": lim.safety_silent_s, "baud": mission.robot.baud,
    }


def model_warning(mission: Mission, robot: Any) -> str | None:
    """Why the model in use may be wrong for this robot: the mission forces a model other than
    the one the robot's SYNC2 subclass names, or the subclass is unknown (p2dx fallback)."""
    from p2dx.params import known_models

    forced = mission.robot.forced_model
    reported = (robot.identity.subclass or "").strip().lower()
    if forced is not None and reported in known_models() and reported != forced:
        return (f"the mission forces model {forced} but the robot reports subclass {reported}: "
                f"odometry, speeds and sonar ranges are converted with {forced}'s factors "
                f"(give robot.model: auto or --model {reported})")
    return getattr(robot, "model_warning", None)


def header_record(mission: Mission, robot: Any, extra: dict[str, Any] | None = None) -> dict:
    """The header fields (without ``type``) for a run of ``mission`` on ``robot``."""
    from p2dx import __version__

    ident = robot.identity
    rec: dict[str, Any] = {
        "mission": mission.name,
        "source": mission.source,
        "robot": {"name": ident.name, "class": ident.robot_class, "subclass": ident.subclass},
        "port": robot.description,
        "params": params_record(robot.params),
        "fusion": fusion_record(mission),
        "version": __version__,
        "frame": "world: mission start pose composed with odometry",
        "start": {"x": mission.start.x, "y": mission.start.y,
                  "heading_deg": mission.start.heading_deg},
        "waypoints": [{"x": w.x, "y": w.y, "tolerance": w.tolerance_m,
                       **({"name": w.name} if w.name else {})} for w in mission.waypoints],
        "limits": mission.data.get("limits", {}),
        "overrides": list(mission.overrides),
        "mission_data": mission.data,
        "wall_time": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "safety": safety_header(mission),
    }
    warning = model_warning(mission, robot)
    if warning:
        rec["model_warning"] = warning
    if extra:
        rec.update(extra)
    return rec


class OutputError(Exception):
    """The log or capture file cannot be written; raised before anything is connected.

    Attributes:
        what: ``"log"`` or ``"capture"``.
        path: the file.
        reason: why (the OS error text).
    """

    def __init__(self, what: str, path: str, reason: str) -> None:
        super().__init__(f"cannot write the {what} file {path}: {reason}")
        self.what = what
        self.path = path
        self.reason = reason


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
    can_src: Any = None  # the CAN range board's source (docs/can.md), if the mission has one
    cam_src: Any = None  # the camera's source (docs/flow.md), if the mission has one
    outcome, reason = "error", "the run did not start"
    cycles = 0
    first, t = True, 0.0  # bound before the header is written: a full disk fails there
    failure: Exception | None = None
    wps = mission.waypoints
    x0, y0, th0 = mission.start.x, mission.start.y, mission.start.theta
    first, t = True, 0.0  # before the try: a failure while placing the robot ends the run too
    t_abort = 0.0
    last_world: RobotState | None = None  # the last pose seen (world frame), for a reconnect
    last_cmd = (0.0, 0.0)
    reanchor_due = False
    pose_unc_m, heading_unc_rad = 0.0, 0.0  # accumulated over reconnects
    stats_fn = getattr(robot, "stats", None)
    link_seen: dict[str, float] = stats_fn().as_dict() if stats_fn is not None else {}
    link_next = LINK_CHECK_S
    try:
        unsubscribe = robot.on_event(robot_event)
        placed = place(robot, mission.start) if place is not None else {}
        header = header_record(mission, robot, {**(header_extra or {}), **placed})
        writer.header(**header)
        if header.get("model_warning"):
            log_event("model_mismatch", 0.0, header["model_warning"])
        sources = None
        more: list[Any] = []
        if mission.can is not None:
            from navfusion.sources.can_range import CanRangeSource

            can_src = CanRangeSource(mission.can)
            more.append(can_src)
        if mission.camera is not None:
            from navfusion.sources.camera import CameraSource, open_feed

            cam_src = CameraSource(mission.camera, open_feed(mission.camera, clock.now),
                                   mission.robot.baud)
            more.append(cam_src)
        if more:
            sources = (SonarSource(SonarRing.from_params(robot.params),
                                   mission.fusion.stale_sonar_s), *more)
        loop = build_loop(mission.fusion, robot.params, (wps[0].x, wps[0].y), wps[0].tolerance_m,
                          baud=mission.robot.baud, sources=sources)
        route = _map_route(mission, robot.params, log_event, lambda: t)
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
                reanchor_due = last_world is not None
                continue
            if first:
                t_origin[0] = raw.t
                first = False
            drain()  # what happened while waiting (a dead-man stop) goes before this cycle's
            if reanchor_due and last_world is not None:
                # the robot reset its odometry at OPEN: continue from the last pose seen
                reanchor_due = False
                x0, y0, th0 = reanchor((last_world.x, last_world.y, last_world.theta),
                                       (raw.x, raw.y, raw.theta))
                motion = gap_motion_s(getattr(robot, "deadman_s", 0.5),
                                      getattr(robot, "link_timeout_s", 2.0),
                                      getattr(robot, "watchdog_s", 2.0),
                                      getattr(robot, "sip_cycle_s", 0.1))
                lim = mission.fusion.limits
                dp, dh = gap_uncertainty(max(abs(last_world.v), abs(last_cmd[0])),
                                         max(abs(last_world.omega), abs(last_cmd[1])),
                                         motion, lim.safety_decel_m_s2,
                                         lim.safety_rot_decel_rad_s2)
                pose_unc_m += dp
                heading_unc_rad += dh
                g = wps[-1]
                ahead = math.hypot(g.x - last_world.x, g.y - last_world.y)
                at_goal = position_bound_at(pose_unc_m, heading_unc_rad, ahead)
                log_event("pose_reanchored", max(rel(raw.t), t_logged[0]),  # after reconnected
                          f"odometry restarted at the reconnect: continuing from the last pose "
                          f"seen, uncertain by up to {pose_unc_m:.2f} m and "
                          f"{math.degrees(heading_unc_rad):.0f} deg",
                          pose=[last_world.x, last_world.y, last_world.theta],
                          odometry=[raw.x, raw.y, raw.theta], uncertainty_m=pose_unc_m,
                          heading_uncertainty_rad=heading_unc_rad, at_goal_m=at_goal)
                if at_goal > g.tolerance_m:
                    raise _Stop("link_lost", f"pose uncertain by up to {at_goal:.2f} m at the "
                                f"goal after the reconnect (tolerance {g.tolerance_m:g} m): "
                                "aborted rather than claim the goal on an unknown pose")
            state = to_world(raw, x0, y0, th0)
            last_world = state
            if route is not None and route.goal is None:
                route.set_goal(wps[0].x, wps[0].y, wps[0].tolerance_m, (state.x, state.y))
            # waypoint switching: an intermediate waypoint counts as reached before the step
            while wp < len(wps) - 1 and _reached(loop, route, state, wps[wp]):
                log_event("goal_reached", rel(raw.t), f"waypoint {wp + 1} of {len(wps)}",
                          index=wp, final=False, x=wps[wp].x, y=wps[wp].y)
                wp += 1
                loop.set_goal(wps[wp].x, wps[wp].y, wps[wp].tolerance_m)
                if route is not None:
                    route.set_goal(wps[wp].x, wps[wp].y, wps[wp].tolerance_m,
                                   (state.x, state.y), t)
            if route is not None:  # the goal controller steers to the carrot on the path
                loop.set_goal(*route.target(state.x, state.y))
            rec = loop.step(state)
            if route is not None:
                route.observe(state.x, state.y, rec.t, echo_points(rec.observations))
            t = rec.t
            robot.set_velocity(*rec.cmd)
            last_cmd = (rec.cmd.v, rec.cmd.omega)
            extra: dict[str, Any] = {"waypoint": wp}
            if can_src is not None:
                for e in can_src.events():
                    log_event(e.kind, rel(e.t), e.detail, **e.fields)
                co = rec.observations.get("can")
                if co is not None:  # per sensor: the fresh range (m) or None (plot: the hits)
                    extra["can"] = [None if r.stale else r.range_m for r in co.readings]
            if cam_src is not None:
                cam = rec.observations.get("camera")
                if cam is not None:  # the frame used: its number, age (s) and drops so far
                    extra["camera"] = {"seq": cam.seq, "age_s": round(cam.age_s, 3),
                                       "dropped": cam.dropped}
            tr = truth() if truth is not None else None
            if tr is not None and "true_pose" in tr:
                extra["true_pose"] = tr["true_pose"]
            rec_json = rec.to_json()
            writer.cycle(rec_json, **extra)
            cycles += 1
            if stats_fn is not None and rel(raw.t) >= link_next:
                link_next = rel(raw.t) + LINK_CHECK_S
                counters = stats_fn().as_dict()
                what = link_errors(link_seen, counters)
                if what is not None:
                    log_event("link_errors", rel(raw.t), f"{what} since t = "
                              f"{max(0.0, rel(raw.t) - LINK_CHECK_S):.1f} s",
                              **{k: counters[k] for k, _ in _LINK_COUNTERS})
                link_seen = counters
            if progress is not None:
                g = wps[wp]
                progress({
                    "t": t, "waypoint": wp, "waypoints": len(wps),
                    "distance_m": math.hypot(g.x - state.x, g.y - state.y),
                    "v": rec.cmd.v, "omega": rec.cmd.omega, "shares": info_shares(rec_json),
                })
            if rec.goal_reached:
                robot.stop()
                more = {"pose_uncertainty_m": pose_unc_m} if pose_unc_m else {}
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
        _stop_and_close(robot)
        unsubscribe()
        if can_src is not None:
            can_src.close()
        if cam_src is not None:
            cam_src.close()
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
    return RunResult(outcome, reason, summary, str(writer.path) if writer.path else None, cycles)


def _map_route(mission: Mission, params: Any, log_event: Callable[..., None],
               now: Callable[[], float]) -> Route | None:
    """The global planner's route on the mission's map (None without a map); its plan /
    replan / no_path events go to the log with the path (docs/maps.md)."""
    if mission.map is None:
        return None

    def on_event(kind: str, detail: str, fields: dict[str, Any]) -> None:
        log_event(kind, now(), detail, **fields)

    return route_for_map(mission.map, params.robot_width_m / 2.0, on_event=on_event)


def _reached(loop: Any, route: Route | None, state: RobotState, w: Any) -> bool:
    """An intermediate waypoint reached: the loop's goal test, or with a route (whose carrot
    is the loop's goal) the robot within the waypoint's tolerance of it."""
    if route is None:
        return bool(loop.goal_reached(state))
    return math.hypot(w.x - state.x, w.y - state.y) <= w.tolerance_m


def _stop_and_close(robot: Any) -> None:
    """Stop the robot and close the link, whatever state it is in (never raises)."""
    for step in (robot.stop, robot.close):
        try:
            step()
        except KeyboardInterrupt:  # a second Ctrl-C: still close
            try:
                robot.close()
            except Exception:
                pass
            break
        except Exception as exc:  # link already down, robot closed...
            log.info("while stopping: %s", exc)


def open_writer(mission: Mission) -> TelemetryWriter:
    """The telemetry writer of a mission (in memory only if it has no log path).

    Raises:
        OutputError: the log file cannot be created.
    """
    try:
        return TelemetryWriter(Path(mission.log) if mission.log else None)
    except OSError as exc:
        raise OutputError("log", str(mission.log), exc.strerror or str(exc)) from None


def check_capture(path: str | None) -> None:
    """Fail before connecting if the capture file cannot be written (it is created by
    :meth:`p2dx.robot.Robot.connect`; a file this check creates is removed again).

    Raises:
        OutputError: the capture file cannot be created.
    """
    if not path:
        return
    p = Path(path)
    existed = p.exists()
    try:
        with open(p, "ab"):
            pass
    except OSError as exc:
        raise OutputError("capture", str(path), exc.strerror or str(exc)) from None
    if not existed:
        p.unlink(missing_ok=True)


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
        _stop_and_close(robot)
        writer.close()
        raise


def with_simstat(robot: Any, truth: TruthFn | None) -> TruthFn | None:
    """``truth`` with ``true_pose`` taken from the simulator's SIMSTAT packets when the robot is
    a simulator streaming them (the transport's truth, if any, still gives collisions; without
    streaming, on a slow serial line, the transport's true pose stays)."""
    if getattr(robot, "simulator", None) is None:
        return truth

    def combined() -> dict[str, Any]:
        out = dict(truth() or {}) if truth is not None else {}
        if getattr(robot, "sim_stat_streaming", False):  # then only the simulator's own word
            out.pop("true_pose", None)
            out.update(simstat_truth(robot) or {})
        return out

    return combined


def transport_options(mission: Mission) -> dict[str, Any]:
    """What a simulated transport needs from the mission: world (name or path), seed, start
    pose (x m, y m, theta rad, world frame) and the firmware's baud; real ports ignore them."""
    s = mission.start
    return {"world": mission.world, "seed": mission.seed, "start": (s.x, s.y, s.theta),
            "baud": mission.robot.baud}


def simulation_fields(robot: Any) -> tuple[TruthFn | None, dict[str, Any]]:
    """(truth function, log header fields) if the robot's link is a simulated one, else
    (None, {}). The truth is read from the link in use at each call (a reconnect may swap it)."""
    from p2dx.transport_base import SimulatedTransport

    link = robot.transport
    if not isinstance(link, SimulatedTransport):
        return None, {}
    info = link.simulation_info()

    checked: list[Any] = [link, True]  # the link last checked and whether it is simulated

    def truth() -> dict[str, Any]:
        now = robot.transport
        if now is not checked[0]:  # a runtime-checkable Protocol's isinstance costs ~10 us
            checked[:] = [now, isinstance(now, SimulatedTransport)]
        return now.ground_truth() if checked[1] else {}

    return truth, {
        "simulation": {k: info[k] for k in ("clock", "seed", "profile", "sonar_noise_m")},
        "world_geometry": info["world_geometry"],
    }
