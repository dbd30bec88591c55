"""Why a run failed, from its telemetry records alone (docs/fusion.md §14.1).

:func:`diagnose` is a pure classifier over the log's records (header, cycles, events): it looks
at the last :data:`WINDOW_S` of the run and names one failure mode, with a sentence of the
numbers it decided on. The summary (:func:`navfusion.metrics.summarize`) carries it as
``failure`` / ``failure_detail``, ``sim`` and ``run`` print it, and the sweep writes it as the
``reason`` column. Tests feed it synthetic logs with known answers
(tests/navfusion/test_nf_diagnose.py).

Failure modes, checked in this order (the first that holds wins):

* ``collision``: a ``collision`` event (simulation) or the run was aborted for one.
* any other abort that is not a timeout (``stall``, ``blind``, ``link_lost``, ``estop``,
  ``interrupted``, ``error``): that reason, as the runner logged it.
* ``escape_failed`` (held by the safety filter although it tried to escape): as
  ``safety_stop`` below, and the safety escape (docs/safety.md "Escape") started at least once
  in the window: backing off and turning toward the plan did not open a way.
* ``safety_stop`` (stopped short by the safety filter): over the window the robot moved at
  under :data:`STILL_SPEED_M_S` on average while the filter changed at least
  :data:`SAFETY_SHARE` of the commands.
* ``oscillating``: the commanded omega changed sign at least :data:`REVERSALS_PER_MIN` times
  a minute (0.05 rad/s dead band, :func:`navfusion.metrics.sign_reversals_per_min`) and the
  robot got less than :data:`PROGRESS_M` closer to the goal.
* ``trapped``: every position of the window lies within :data:`TRAP_RADIUS_M` of their mean,
  and it got less than :data:`PROGRESS_M` closer (a pocket, a U, crawling in place).
* ``blocked_door``: it kept moving (at least :data:`MOVING_PATH_M` of path) without getting
  :data:`PROGRESS_M` closer, and a wall stands between it and the goal: a wall of the world
  (simulation) crosses the straight line to the goal, or, without a world, the sonar looking
  nearest the goal's bearing reads shorter than the goal's distance. In a two-room world: it
  shuttled along the dividing wall and never found the door.
* ``timeout``: none of these, i.e. still progressing when the time ran out (too slow).

Units: m, s, m/s, rad/s.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from typing import Any, NamedTuple

from navfusion.metrics import sign_reversals_per_min, split_records
from p2dx.conventions import wrap_angle

WINDOW_S = 30.0
"""The stretch at the end of the run that is judged (s); the whole run if shorter."""
STILL_SPEED_M_S = 0.05
"""Mean speed (m/s) under which the robot counts as standing."""
SAFETY_SHARE = 0.5
"""Share of the window's commands the safety filter must have changed for ``safety_stop``."""
REVERSALS_PER_MIN = 20.0
"""Omega sign reversals per minute from which the steering counts as oscillating."""
TRAP_RADIUS_M = 1.0
"""Radius (m) around the window's mean position that a trapped robot never leaves."""
PROGRESS_M = 0.5
"""Getting at least this much closer to the goal over the window (m) is progress."""
MOVING_PATH_M = 2.0
"""Path (m) over the window from which a robot counts as moving."""

PASS_THROUGH = ("stall", "blind", "link_lost", "estop", "interrupted", "error")
"""Abort reasons the runner already names precisely; the classifier keeps them."""


class Diagnosis(NamedTuple):
    """``reason`` (None for a run that reached its goal) and a one-line ``detail``."""

    reason: str | None
    detail: str


def _segments_cross(p: Sequence[float], q: Sequence[float], a: Sequence[float],
                    b: Sequence[float]) -> bool:
    """True if segment p-q crosses segment a-b (touching counts)."""
    def orient(o, u, w) -> float:
        return (u[0] - o[0]) * (w[1] - o[1]) - (u[1] - o[1]) * (w[0] - o[0])

    d1, d2 = orient(a, b, p), orient(a, b, q)
    d3, d4 = orient(p, q, a), orient(p, q, b)
    return (d1 * d2 <= 0.0) and (d3 * d4 <= 0.0)


def wall_between(pos: Sequence[float], goal: Sequence[float], header: dict[str, Any],
                 cycle: dict[str, Any]) -> bool:
    """True if a wall stands between ``pos`` (x, y, theta) and ``goal`` (x, y): a world segment
    crossing the line (the header's ``world_geometry``), else the sonar whose heading is
    nearest the goal's bearing reads shorter than the goal's distance (m)."""
    world = header.get("world_geometry") or {}
    segs = world.get("segments") or []
    if segs:
        return any(_segments_cross(pos[:2], goal, s[:2], s[2:4]) for s in segs)
    poses = (header.get("params") or {}).get("sonar_poses") or []
    sonar = cycle.get("sonar") or []
    if not poses or not sonar:
        return False
    rho = math.hypot(goal[0] - pos[0], goal[1] - pos[1])
    bearing = wrap_angle(math.atan2(goal[1] - pos[1], goal[0] - pos[0]) - pos[2])
    best = min(range(min(len(poses), len(sonar))),
               key=lambda i: abs(wrap_angle(_heading(poses[i]) - bearing)))
    r = sonar[best]
    return r is not None and r < rho


def _heading(pose: Any) -> float:
    """A logged sonar pose's heading (rad): a mapping with ``heading_rad`` or [x, y, th]."""
    if isinstance(pose, dict):
        return float(pose.get("heading_rad", 0.0))
    return float(pose[2])


def _outcome(events: list[dict[str, Any]]) -> str | None:
    if any(e.get("kind") == "goal_reached" and e.get("final") for e in events):
        return "goal_reached"
    aborted = [e for e in events if e.get("kind") == "aborted"]
    return str(aborted[-1].get("reason", "aborted")) if aborted else None


def diagnose(records: Iterable[dict[str, Any]]) -> Diagnosis:
    """The failure mode of a run from its records (see the module doc)."""
    header, cycles, events = split_records(records)
    outcome = _outcome(events)
    if outcome == "goal_reached":
        return Diagnosis(None, "goal reached")
    n_coll = sum(1 for e in events if e.get("kind") == "collision")
    if n_coll or outcome == "collision":
        return Diagnosis("collision", f"{max(n_coll, 1)} collision(s) with the world")
    if outcome in PASS_THROUGH:
        return Diagnosis(outcome, f"aborted by the runner: {outcome}")
    if not cycles:
        return Diagnosis(outcome or "incomplete", "no control cycle in the log")

    t_end = float(cycles[-1]["t"])
    win = [c for c in cycles if float(c["t"]) >= t_end - WINDOW_S]
    use_true = all(c.get("true_pose") for c in win)
    pts = [c["true_pose"] if use_true else c["pose"] for c in win]
    goal = win[-1].get("goal") or (header.get("waypoints") or [{}])[-1]
    if isinstance(goal, dict):
        goal = (goal.get("x", 0.0), goal.get("y", 0.0))
    span_s = max(float(win[-1]["t"]) - float(win[0]["t"]), 1e-9)

    def rho(p: Sequence[float]) -> float:
        return math.hypot(goal[0] - p[0], goal[1] - p[1])

    progress = rho(pts[0]) - rho(pts[-1])
    path = sum(math.hypot(pts[k][0] - pts[k - 1][0], pts[k][1] - pts[k - 1][1])
               for k in range(1, len(pts)))
    speed = path / span_s
    mx = sum(p[0] for p in pts) / len(pts)
    my = sum(p[1] for p in pts) / len(pts)
    radius = max(math.hypot(p[0] - mx, p[1] - my) for p in pts)
    changed = sum(1 for c in win if (c.get("safety") or {}).get("changed"))
    share = changed / len(win)
    rev = sign_reversals_per_min([float(c["t"]) for c in win],
                                 [float(c["cmd"][1]) for c in win]) or 0.0
    where = (f"over the last {span_s:.0f} s: {path:.1f} m of path, {progress:+.2f} m toward "
             f"the goal, {rho(pts[-1]):.1f} m from it at the end")

    escapes = sum(1 for c in win if (c.get("safety") or {}).get("recovery_event") == "recovery")
    if speed < STILL_SPEED_M_S and share >= SAFETY_SHARE and escapes:
        return Diagnosis("escape_failed", f"held by the safety filter ({100 * share:.0f}% of "
                                          f"the commands changed) after {escapes} escape(s) "
                                          f"{where}")
    if speed < STILL_SPEED_M_S and share >= SAFETY_SHARE:
        return Diagnosis("safety_stop", f"stopped short by the safety filter ({100 * share:.0f}%"
                                        f" of the commands changed) {where}")
    if rev >= REVERSALS_PER_MIN and progress < PROGRESS_M:
        return Diagnosis("oscillating", f"steering reversed {rev:.0f} times a minute {where}")
    if radius < TRAP_RADIUS_M and progress < PROGRESS_M:
        return Diagnosis("trapped", f"stayed within {radius:.2f} m of one place {where}")
    if path >= MOVING_PATH_M and progress < PROGRESS_M and wall_between(
            pts[-1], goal, header, win[-1]):
        return Diagnosis("blocked_door", f"kept moving with a wall between it and the goal "
                                         f"{where}")
    return Diagnosis(outcome or "incomplete", f"still progressing when the time ran out {where}")
