"""Run a mission on a connected robot: the fused loop once per SIP, until the goal or a stop.

The loop body is exactly::

    state = robot.wait_sip()          # one SIP (p2dx.state.RobotState)
    rec = loop.step(state)            # controllers -> fusion -> hard limits
    robot.set_velocity(*rec.cmd)      # (v m/s, omega rad/s)
    log.cycle(rec.to_json())          # docs/design.md "cycle" record, flushed

Stop conditions: the last waypoint reached (``goal_reached``), the mission timeout, a stall
longer than ``limits.stall_abort_s``, no fresh front sonar reading for ``limits.blind_abort_s``
(``blind``; a ``blind`` event is logged when it starts), a collision (simulation), the link lost
without a successful reconnection, Ctrl-C or SIGTERM (``interrupted``; the CLI turns SIGTERM
into a KeyboardInterrupt), or any error. Every path out stops the robot
and closes the connection (``finally``), logs an ``aborted`` event with the reason when the goal
was not reached, and writes the summary.

Frames: the robot's odometry starts at (0, 0, 0) when the connection opens; the mission's start
pose places that origin in the world, so ``pose`` in the log and everything the controllers see
is odometry expressed in the world frame (start ⊕ odometry). Units: SI throughout.

Why one module of this length: every stop condition and every path out of the loop (each one
stops the robot) is in :func:`run_loop` and its ``finally``, so that the safety review of the
loop reads one function rather than a call graph.
"""

from __future__ import annotations

import logging
import math
import time
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from navfusion.loop import build_loop
from navfusion.metrics import info_shares, summarize
from navfusion.mission import Mission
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
"""How long the runner waits for the client to reconnect after a link loss (s)."""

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
        "waypoints": [{"x": w.x, "y": w.y, "tolerance": w.tolerance_m} for w in mission.waypoints],
        "limits": mission.data.get("limits", {}),
        "overrides": list(mission.overrides),
        "mission_data": mission.data,
        "wall_time": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "safety": safety_header(mission),
    }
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

    Returns:
        The :class:`RunResult`; KeyboardInterrupt is turned into ``interrupted``.
    """
    pending: deque[tuple[str, float, str]] = deque()
    t_origin = [clock.now()]

    def rel(t_clock: float) -> float:
        return t_clock - t_origin[0]

    def robot_event(e: Any) -> None:  # may run in the reader thread: only queue it
        pending.append((e.kind, rel(e.t), e.detail))

    def log_event(kind: str, t: float, detail: str = "", **fields: Any) -> None:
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
    outcome, reason = "error", "the run did not start"
    cycles = 0
    failure: Exception | None = None
    wps = mission.waypoints
    x0, y0, th0 = mission.start.x, mission.start.y, mission.start.theta
    try:
        unsubscribe = robot.on_event(robot_event)
        writer.header(**header_record(mission, robot, header_extra))
        loop = build_loop(mission.fusion, robot.params, (wps[0].x, wps[0].y), wps[0].tolerance_m,
                          baud=mission.robot.baud)
        robot.enable_motors()
        wp = 0
        stall_since: float | None = None
        blind_since: float | None = None
        blind_cycles = 0
        collisions0: int | None = None
        first = True
        t = 0.0
        while True:
            drain()
            try:
                raw = robot.wait_sip(SIP_WAIT_S)
            except TimeoutError:
                continue
            except LinkLost as exc:
                drain()
                if not robot.wait_connected(RECONNECT_WAIT_S):
                    raise _Stop("link_lost", str(exc)) from None
                drain()
                robot.enable_motors()
                continue
            if first:
                t_origin[0] = raw.t
                first = False
            state = to_world(raw, x0, y0, th0)
            # waypoint switching: an intermediate waypoint counts as reached before the step
            while wp < len(wps) - 1 and loop.goal_reached(state):
                log_event("goal_reached", rel(raw.t), f"waypoint {wp + 1} of {len(wps)}",
                          index=wp, final=False, x=wps[wp].x, y=wps[wp].y)
                wp += 1
                loop.set_goal(wps[wp].x, wps[wp].y, wps[wp].tolerance_m)
            rec = loop.step(state)
            t = rec.t
            robot.set_velocity(*rec.cmd)
            extra: dict[str, Any] = {"waypoint": wp}
            tr = truth() if truth is not None else None
            if tr is not None:
                extra["true_pose"] = tr["true_pose"]
            rec_json = rec.to_json()
            writer.cycle(rec_json, **extra)
            cycles += 1
            if progress is not None:
                g = wps[wp]
                progress({
                    "t": t, "waypoint": wp, "waypoints": len(wps),
                    "distance_m": math.hypot(g.x - state.x, g.y - state.y),
                    "v": rec.cmd.v, "omega": rec.cmd.omega, "shares": info_shares(rec_json),
                })
            if rec.goal_reached:
                robot.stop()
                log_event("goal_reached", t, f"goal ({wps[wp].x:g}, {wps[wp].y:g}) reached",
                          index=wp, final=True, x=wps[wp].x, y=wps[wp].y)
                outcome, reason = "goal_reached", None
                break
            if tr is not None:
                n = int(tr.get("collisions", 0))
                if collisions0 is None:
                    collisions0 = n
                elif n > collisions0:
                    log_event("collision", t, "the robot touched an obstacle",
                              true_pose=tr["true_pose"])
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
        # the CLI's signal handler says which signal it was ("SIGINT", "SIGTERM")
        sig = exc.args[0] if exc.args and isinstance(exc.args[0], str) else None
        outcome, reason = "interrupted", sig or "Ctrl-C"
    except LinkLost as exc:
        outcome, reason = "link_lost", str(exc)
    except P2dxError as exc:
        outcome, reason = "error", str(exc)
    except Exception as exc:  # a bug: stop, log, summarise, then let it propagate
        outcome, reason, failure = "error", f"{type(exc).__name__}: {exc}", exc
    finally:
        _stop_and_close(robot)
        unsubscribe()
    try:
        drain()
        t_end = rel(clock.now()) if not first else 0.0
        if outcome != "goal_reached":
            log_event("aborted", max(t, min(t_end, t + 1.0)), reason or outcome, reason=outcome)
        summary = summarize(writer.records)
        writer.summary(summary)
    finally:
        writer.close()
    if failure is not None:
        raise failure
    return RunResult(outcome, reason, summary, str(writer.path) if writer.path else None, cycles)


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
) -> RunResult:
    """Connect to the mission's robot in real time and run the mission.

    Every port goes through :meth:`p2dx.robot.Robot.connect`: a device, ``socket://``, a pty
    from ``navfusion mock --pty``, or a registered transport such as the mock (``mock``,
    ``mock://?profile=mobilesim``), which gets the mission's world, seed and start pose as
    :func:`transport_options`. A transport that can tell the truth
    (:class:`p2dx.transport_base.SimulatedTransport`) adds it to the log. The log and capture
    files are opened (checked) first, so an unwritable path fails before a byte is sent to the
    robot. ``header_extra`` adds fields to the log header (the CLI: where the port came from).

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
    writer = open_writer(mission)
    try:
        robot = Robot.connect(mission.robot.port, mission.robot.baud, model=mission.robot.model,
                              clock=clock, capture=mission.capture,
                              transport_options=transport_options(mission), **kw)
    except BaseException:
        writer.close()
        if writer.path is not None and not log_existed:  # leave no empty log behind
            writer.path.unlink(missing_ok=True)
        raise
    truth, extra = simulation_fields(robot)
    extra.update(header_extra or {})
    try:
        return run_loop(mission, robot, clock, writer, header_extra=extra, truth=truth,
                        progress=progress, on_event=on_event)
    except BaseException:  # run_loop stops and closes on every path; this covers its first line
        _stop_and_close(robot)
        writer.close()
        raise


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
