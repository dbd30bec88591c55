"""Summary figures of a run, computed from its telemetry records only.

The runner writes the summary with :func:`summarize` over the records it has just written, and
anyone can recompute it from the log file (``summarize(read_log(f).records)``) and get the same
numbers. Definitions (docs/fusion.md §14, with its two pitfalls fixed):

* ``outcome``: ``goal_reached`` (a final ``goal_reached`` event), else the ``reason`` of the
  ``aborted`` event (``timeout``, ``collision``, ``stall``, ``link_lost``, ``estop``,
  ``interrupted``, ``error``), else ``incomplete`` (the log just ends).
* ``time_s``: from the first to the last cycle (s); ``time_to_goal_s``: to the final
  ``goal_reached`` event, None if not reached.
* ``path_length_m``: sum of the distances between successive positions, true pose in
  simulation (``path_source: true_pose``), odometry otherwise; ``odometry_path_length_m`` always.
* ``min_clearance_m``: in simulation, the smallest distance from the robot's footprint polygon
  (the header's ``params.footprint``, :mod:`p2dx.footprint`; a disc of ``robot_radius_m`` for
  older logs without it) to any obstacle of the world in the header, at the true poses
  (``clearance_source: world``; 0 = contact); otherwise the smallest sonar range seen
  (``sonar``: the transducers sit on the body's edge, so a range is a clearance).
* ``safety_interventions``: cycles where the safety filter changed the command;
  ``safety_no_admissible``: cycles where it found no admissible command and braked;
  ``safety_recoveries``: escapes started (the filter held the robot, docs/safety.md "Escape");
  ``safety``: ``on``, ``off`` (switched off explicitly) or None (a log without the filter).
* smoothness on the commands sent: ``rms_angular_accel_rad_s2`` = RMS of Δω/Δt,
  ``rms_linear_accel_m_s2`` = RMS of Δv/Δt and ``rms_linear_jerk_m_s3`` = RMS of the second
  difference of v, each difference divided by its own Δt (midpoint times for the second),
  Δt floored at half a SIP cycle (:data:`MIN_DT_S`).
* ``aol_rad_m``: angle over length, Σ abs(wrapped Δθ) / path length (rad/m).
* ``failure``, ``failure_detail``: why a run that did not reach its goal failed (``trapped``,
  ``oscillating``, ``blocked_door``, ``safety_stop``, ``timeout``, ``collision``, ...) and the
  numbers behind it, from :func:`navfusion.diagnose.diagnose`; None for a reached goal.
* ``pose_error_mean_m`` / ``_max_m``, ``heading_error_mean_rad`` / ``_max_rad``: the pose
  the loop used against the true pose (:mod:`navfusion.localise.figures`); None without truth.
* ``centring_offset_rms`` (:func:`centring_offset_rms`, a sweep column): RMS of the true
  lateral offset from the corridor's centre line (docs/flow.md).

Over 400 lines: every figure of a run computed from its log stays in this one module, so the
summary, the sweep's columns and the tests cannot disagree on a definition.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from typing import Any

from p2dx.conventions import SIP_CYCLE_S, wrap_angle

SUMMARY_KEYS = (
    "outcome", "reason", "method", "waypoints_reached", "waypoints", "time_s", "time_to_goal_s",
    "path_length_m", "path_source", "odometry_path_length_m", "min_clearance_m",
    "clearance_source", "collisions", "rms_angular_accel_rad_s2", "rms_linear_accel_m_s2",
    "rms_linear_jerk_m_s3", "aol_rad_m", "mean_speed_m_s", "final_distance_to_goal_m", "cycles",
    "missed_sips", "overruns", "safety", "safety_interventions", "safety_no_admissible",
    "safety_recoveries", "failure", "failure_detail", "pose_error_mean_m", "pose_error_max_m",
    "heading_error_mean_rad", "heading_error_max_rad",
)


def _rms(xs: Sequence[float]) -> float | None:
    if not xs:
        return None
    return math.sqrt(sum(x * x for x in xs) / len(xs))


MIN_DT_S = 0.5 * SIP_CYCLE_S
"""Floor on Δt in the smoothness figures (s): half a SIP cycle, the loop's own rule. Two SIPs
decoded a few ms apart (a backlog right after OPEN) would otherwise turn one ordinary command
change into an enormous acceleration."""


def derivatives(
    ts: Sequence[float], xs: Sequence[float], min_dt: float = 0.0
) -> tuple[list[float], list[float]]:
    """First and second finite differences of ``xs`` over times ``ts``, divided by Δt.

    Returns (first, second): first[k] = (x[k+1]-x[k])/max(t[k+1]-t[k], min_dt) at the midpoint
    times; second = the same applied to first over the midpoint times. Pairs with Δt <= 0 are
    skipped.
    """
    d1: list[float] = []
    m1: list[float] = []
    for k in range(1, len(xs)):
        dt = ts[k] - ts[k - 1]
        if dt <= 0:
            continue
        d1.append((xs[k] - xs[k - 1]) / max(dt, min_dt))
        m1.append(0.5 * (ts[k] + ts[k - 1]))
    d2: list[float] = []
    for k in range(1, len(d1)):
        dt = m1[k] - m1[k - 1]
        if dt <= 0:
            continue
        d2.append((d1[k] - d1[k - 1]) / max(dt, min_dt))
    return d1, d2


def point_clearance(
    x: float, y: float, segments: Sequence[Sequence[float]], circles: Sequence[Sequence[float]]
) -> float:
    """Distance (m) from (x, y) to the nearest segment [x1, y1, x2, y2] or circle [cx, cy, r]
    surface (0 inside a circle); inf if there is no obstacle."""
    best = math.inf
    for x1, y1, x2, y2 in segments:
        ex, ey = x2 - x1, y2 - y1
        l2 = ex * ex + ey * ey
        u = 0.0 if l2 <= 0 else ((x - x1) * ex + (y - y1) * ey) / l2
        u = 0.0 if u < 0.0 else 1.0 if u > 1.0 else u
        d = math.hypot(x - (x1 + u * ex), y - (y1 + u * ey))
        if d < best:
            best = d
    for cx, cy, r in circles:
        d = max(math.hypot(x - cx, y - cy) - r, 0.0)
        if d < best:
            best = d
    return best


def info_shares(cycle: dict[str, Any], channel: int = 1) -> dict[str, float]:
    """Each controller's share of the information on ``channel`` (0 = v, 1 = omega) in one
    cycle record, in [0, 1]; all 0 if nobody has an opinion."""
    ctrls = cycle.get("controllers") or {}
    infos = {}
    for name, c in ctrls.items():
        inf = (c.get("info") or [0.0, 0.0])[channel]
        infos[name] = 0.0 if inf is None else float(inf)
    total = sum(infos.values())
    if total <= 0:
        return {n: 0.0 for n in infos}
    return {n: i / total for n, i in infos.items()}


def _path_length(points: Sequence[Sequence[float]]) -> float:
    total = 0.0
    for k in range(1, len(points)):
        total += math.hypot(points[k][0] - points[k - 1][0], points[k][1] - points[k - 1][1])
    return total


def split_records(
    records: Iterable[dict[str, Any]],
) -> tuple[dict[str, Any], list[dict[str, Any]], list[dict[str, Any]]]:
    """A log's records as (header, cycles, events); other records (a summary) are left out."""
    header: dict[str, Any] = {}
    cycles: list[dict[str, Any]] = []
    events: list[dict[str, Any]] = []
    for r in records:
        t = r.get("type")
        if t == "header":
            header = r
        elif t == "cycle":
            cycles.append(r)
        elif t == "event":
            events.append(r)
    return header, cycles, events


def summarize(records: Iterable[dict[str, Any]]) -> dict[str, Any]:
    """The summary figures of a run from its records (header, cycles, events; a summary record
    in the input is ignored). Units: s, m, m/s, rad/s^2, m/s^2, m/s^3, rad/m."""
    header, cycles, events = split_records(records)

    waypoints = header.get("waypoints") or []
    reached = [e for e in events if e.get("kind") == "goal_reached"]
    aborted = [e for e in events if e.get("kind") == "aborted"]
    final_reached = [e for e in reached if e.get("final")]
    if final_reached:
        outcome, reason = "goal_reached", None
    elif aborted:
        reason = str(aborted[-1].get("reason", "aborted"))
        outcome = reason
    else:
        outcome, reason = "incomplete", "the log ends without a goal or an abort"

    ts = [float(c["t"]) for c in cycles]
    t_first = ts[0] if ts else 0.0
    time_s = (ts[-1] - t_first) if ts else 0.0
    time_to_goal = (float(final_reached[0]["t"]) - t_first) if final_reached else None

    odo = [c["pose"] for c in cycles if c.get("pose")]
    true = [c["true_pose"] for c in cycles if c.get("true_pose")]
    use_true = bool(cycles) and len(true) == len(cycles)
    pts = true if use_true else odo
    path_len = _path_length(pts)
    odo_len = _path_length(odo)

    aol = None
    if len(pts) > 1 and path_len > 0:
        turn = sum(abs(wrap_angle(pts[k][2] - pts[k - 1][2])) for k in range(1, len(pts)))
        aol = turn / path_len

    world = header.get("world_geometry")
    radius = float((header.get("params") or {}).get("robot_radius_m", 0.0) or 0.0)
    min_clear: float | None = None
    clear_src = None
    if use_true and isinstance(world, dict):
        segs = world.get("segments") or []
        circs = world.get("circles") or []
        fp_verts = (header.get("params") or {}).get("footprint")
        if (segs or circs) and fp_verts:
            min_clear = footprint_clearance(fp_verts, true, segs, circs)
        elif segs or circs:
            min_clear = min(point_clearance(p[0], p[1], segs, circs) for p in true) - radius
        clear_src = "world"
    else:
        rmin = math.inf
        for c in cycles:
            for r in c.get("sonar") or []:
                if r is not None and r < rmin:
                    rmin = r
        min_clear = rmin if math.isfinite(rmin) else None
        clear_src = "sonar"

    vs = [float(c["cmd"][0]) for c in cycles]
    ws = [float(c["cmd"][1]) for c in cycles]
    dv, ddv = derivatives(ts, vs, MIN_DT_S)
    dw, _ = derivatives(ts, ws, MIN_DT_S)

    mean_speed = path_len / time_s if time_s > 0 else 0.0
    final_d = None
    if pts and waypoints:
        g = waypoints[-1]
        final_d = math.hypot(g["x"] - pts[-1][0], g["y"] - pts[-1][1])
    last_counters = (cycles[-1].get("counters") or {}) if cycles else {}
    safety_recs = [c.get("safety") for c in cycles]
    safety_state = (header.get("safety") or {}).get("state")
    if safety_state is None and any(r is not None for r in safety_recs):
        safety_state = "on"
    n_wp_reached = len({e.get("index") for e in reached})
    from navfusion.diagnose import diagnose  # it uses this module's figures

    why = diagnose([header, *cycles, *events]) if outcome != "goal_reached" else None
    from navfusion.localise.figures import localisation_error

    return {
        "outcome": outcome,
        "reason": reason,
        "method": (header.get("fusion") or {}).get("method"),
        "waypoints_reached": n_wp_reached,
        "waypoints": len(waypoints),
        "time_s": time_s,
        "time_to_goal_s": time_to_goal,
        "path_length_m": path_len,
        "path_source": "true_pose" if use_true else "odometry",
        "odometry_path_length_m": odo_len,
        "min_clearance_m": min_clear,
        "clearance_source": clear_src,
        "collisions": sum(1 for e in events if e.get("kind") == "collision"),
        "rms_angular_accel_rad_s2": _rms(dw),
        "rms_linear_accel_m_s2": _rms(dv),
        "rms_linear_jerk_m_s3": _rms(ddv),
        "aol_rad_m": aol,
        "mean_speed_m_s": mean_speed,
        "final_distance_to_goal_m": final_d,
        "cycles": len(cycles),
        "missed_sips": int(last_counters.get("missed_sips", 0)),
        "overruns": int(last_counters.get("overruns", 0)),
        "safety": safety_state,
        "safety_interventions": sum(1 for r in safety_recs if r and r.get("changed")),
        "safety_no_admissible": sum(1 for r in safety_recs if r and not r.get("admissible", True)),
        "safety_recoveries": sum(1 for r in safety_recs
                                 if r and r.get("recovery_event") == "recovery"),
        "failure": why.reason if why else None,
        "failure_detail": why.detail if why else None,
        **localisation_error(cycles),  # the pose the loop used vs the truth (docs/localisation.md)
        **camera_failure(events),
    }


def camera_failure(events: Iterable[dict[str, Any]]) -> dict[str, Any]:
    """``camera_failed_s`` (s, run time) and ``camera_failed`` (its sentence) of the run's
    first ``camera_failed`` event (a camera that stopped delivering frames, docs/flow.md), or
    both None."""
    e = next((e for e in events if e.get("kind") == "camera_failed"), None)
    if e is None:
        return {"camera_failed_s": None, "camera_failed": None}
    return {"camera_failed_s": float(e["t"]), "camera_failed": e.get("detail") or ""}


def _safety_line(s: dict[str, Any]) -> str:
    state = s.get("safety")
    if state is None:
        return "-"
    if state == "off":
        return "OFF (switched off explicitly: no collision guarantee)"
    rec = s.get("safety_recoveries") or 0
    return (f"on, {s.get('safety_interventions', 0)} interventions"
            f" ({s.get('safety_no_admissible', 0)} cycles braking, nothing admissible)"
            + (f", {rec} escape(s)" if rec else ""))


def footprint_clearance(
    vertices: Sequence[Sequence[float]], poses: Sequence[Sequence[float]],
    segments: Sequence[Sequence[float]], circles: Sequence[Sequence[float]],
) -> float:
    """Smallest distance (m) from the footprint polygon (robot-frame vertices, m) placed at each
    pose (x, y, theta) to the segments and circles; 0 on contact; inf without obstacles.

    With the compiled kernels (:func:`navfusion.kernels.use_compiled`) the pairs that cannot
    hold the minimum are skipped, the same figure bit for bit (p2dx/footprint_compiled.py).
    """
    import numpy as np

    from navfusion.kernels import use_compiled
    from p2dx.footprint import distances_to_world, polygon

    fp = polygon(np.asarray(vertices, dtype=float))
    segs = np.asarray(segments, dtype=float).reshape(-1, 4)
    circs = np.asarray(circles, dtype=float).reshape(-1, 3)
    if not len(poses):
        return math.inf
    if use_compiled():
        from p2dx.footprint_compiled import min_distance_to_world

        return min_distance_to_world(fp, np.asarray(poses, dtype=float), segs, circs)
    # batched over the poses: the same values as distance_to_world pose by pose
    return float(distances_to_world(fp, np.asarray(poses, dtype=float), segs, circs).min())


def _deg(v: float | None) -> float | None:
    """rad (or rad/s, rad/s^2) -> deg for human output; None stays None (SI stays in the log)."""
    return None if v is None else math.degrees(v)


def format_summary(s: dict[str, Any]) -> str:
    """The summary as short human lines (units in the labels; angles in degrees)."""

    def f(v: Any, fmt: str = "{:.3f}") -> str:
        return "-" if v is None else fmt.format(v)

    out = [f"outcome:          {s['outcome']}"]
    if s.get("reason") and s["outcome"] != "goal_reached":
        out[-1] += f" ({s['reason']})" if s["reason"] != s["outcome"] else ""
    if s.get("failure"):
        out.append(f"why:              {s['failure']}: {s.get('failure_detail') or ''}".rstrip())
    out += [
        f"fusion method:    {s.get('method') or '-'}",
        f"waypoints:        {s.get('waypoints_reached', 0)}/{s.get('waypoints', 0)} reached",
        f"time:             {f(s['time_s'], '{:.1f}')} s"
        + (f" (goal at {s['time_to_goal_s']:.1f} s)"
           if s.get("time_to_goal_s") is not None else ""),
        f"path length:      {f(s['path_length_m'], '{:.2f}')} m ({s['path_source']})",
        f"min clearance:    {f(s['min_clearance_m'])} m ({s['clearance_source']})",
        f"collisions:       {s['collisions']}",
        f"safety filter:    {_safety_line(s)}",
        f"RMS ang. accel.:  {f(_deg(s['rms_angular_accel_rad_s2']))} deg/s^2 (commands)",
        f"RMS lin. jerk:    {f(s['rms_linear_jerk_m_s3'])} m/s^3 (commands)",
        f"mean speed:       {f(s['mean_speed_m_s'])} m/s",
        f"final distance:   {f(s['final_distance_to_goal_m'])} m to the goal",
    ]
    if s.get("camera_failed_s") is not None:
        out.append(f"camera:           failed at {s['camera_failed_s']:.1f} s "
                   f"({s.get('camera_failed') or ''})")
    if s.get("pose_error_max_m") is not None:  # the truth is known (simulation)
        out.append(f"pose error:       mean {s['pose_error_mean_m']:.3f} m, max "
                   f"{s['pose_error_max_m']:.3f} m; heading mean "
                   f"{math.degrees(s['heading_error_mean_rad']):.1f} deg, max "
                   f"{math.degrees(s['heading_error_max_rad']):.1f} deg (vs the true pose)")
    return "\n".join(out)


# --------------------------------------------------------------------------- sweep figures
# Added for `navfusion sweep` (docs/worlds.md, docs/results.md). Each takes plain records or
# arrays, so a test can feed it a synthetic log with a known answer.

OMEGA_DEADBAND_RAD_S = 0.05
"""Commanded omega (rad/s) below which its sign does not count for :func:`sign_reversals_per_min`:
a command dithering around 0 is not a steering reversal."""


def min_footprint_clearance(records: Iterable[dict[str, Any]]) -> float | None:
    """Smallest distance (m) from the robot's footprint polygon to the world over the true poses
    of a simulated log (0 = contact): the header's ``params.footprint`` (ARIA's octagon,
    :mod:`p2dx.footprint`), or the footprint of the header's model for logs written before it
    was recorded; the header's world. None without true poses or obstacles. The same figure as
    the summary's ``min_clearance_m`` with ``clearance_source: world``."""
    header: dict[str, Any] = {}
    poses = []
    for r in records:
        if r.get("type") == "header":
            header = r
        elif r.get("type") == "cycle" and r.get("true_pose"):
            poses.append(r["true_pose"])
    world = header.get("world_geometry") or {}
    segs, circs = world.get("segments") or [], world.get("circles") or []
    if not poses or not (segs or circs):
        return None
    params = header.get("params") or {}
    vertices = params.get("footprint")
    if not vertices:
        from p2dx.footprint import footprint
        from p2dx.params import model_params

        vertices = footprint(model_params(params.get("model") or "p2dx")).to_list()
    return footprint_clearance(vertices, poses, segs, circs)


CENTRING_RAY_M = 5.0
"""A side with no wall within this (m) across the corridor: the cycle is not in a corridor."""


_RAY_BATCH = 512
"""Poses per batch of :func:`_ray_hits_batch` (bounds the (poses, segments) temporaries)."""


def _ray_hits_batch(ox: Any, oy: Any, dx: float, dy: float, segs: Any) -> Any:
    """Distance (m) along the ray from each origin (``ox``, ``oy``: arrays, m) in direction
    (``dx``, ``dy``) to the first segment [x1, y1, x2, y2] (inf if none), in batches of
    origins: each (origin, segment) pair the same arithmetic as one ray at a time."""
    import numpy as np

    s = np.asarray(segs, float).reshape(-1, 4)
    ex, ey = s[:, 2] - s[:, 0], s[:, 3] - s[:, 1]
    den = dx * ey - dy * ex
    out = np.full(len(ox), math.inf)
    for k in range(0, len(ox), _RAY_BATCH):
        qx = s[None, :, 0] - ox[k:k + _RAY_BATCH, None]
        qy = s[None, :, 1] - oy[k:k + _RAY_BATCH, None]
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (qx * ey - qy * ex) / den
            u = (qx * dy - qy * dx) / den
        ok = (np.abs(den) > 1e-12) & (t >= 0.0) & (u >= 0.0) & (u <= 1.0)
        out[k:k + _RAY_BATCH] = np.where(ok, t, math.inf).min(axis=1)
    return out


def centring_offset_rms(records: Iterable[dict[str, Any]]) -> float | None:
    """RMS (m) of the true position's lateral offset from the corridor's centre line: per
    cycle, half the difference of the distances to the walls across the corridor axis (the
    line from the header's start to its last waypoint), over the cycles with a wall on both
    sides within :data:`CENTRING_RAY_M`. None without true poses, walls, or such cycles.
    The start offset is included: the figure is mostly the start transient's."""
    track = _centring_track(records)
    return None if track is None else _rms([off for _, off in track])


CENTRING_STEADY_AFTER_M = 3.0
"""Travel along the corridor axis (m) after which :func:`centring_offset_rms_steady` counts:
past the start transient of a 0.3-0.6 m start offset (docs/results.md)."""


def centring_offset_rms_steady(
    records: Iterable[dict[str, Any]], after_m: float = CENTRING_STEADY_AFTER_M
) -> float | None:
    """RMS (m) of the same lateral offset as :func:`centring_offset_rms`, over the cycles whose
    true position is at least ``after_m`` (m) along the corridor axis from the start: how well
    a controller holds the centre line once there, without the start transient. None as for
    :func:`centring_offset_rms`, or when no cycle is that far along."""
    track = _centring_track(records)
    return None if track is None else _rms([off for s, off in track if s >= after_m])


def _centring_track(records: Iterable[dict[str, Any]]) -> list[tuple[float, float]] | None:
    """Per counted cycle (a wall on both sides within :data:`CENTRING_RAY_M`): the true
    position's distance along the corridor axis from the start (m) and its lateral offset
    (m, + left). None without true poses, walls or an axis."""
    header: dict[str, Any] = {}
    pts = []
    for r in records:
        if r.get("type") == "header":
            header = r
        elif r.get("type") == "cycle" and r.get("true_pose"):
            pts.append(r["true_pose"])
    segs = (header.get("world_geometry") or {}).get("segments") or []
    start, wps = header.get("start") or {}, header.get("waypoints") or []
    if not pts or not segs or not wps or "x" not in start:
        return None
    ax, ay = wps[-1]["x"] - start["x"], wps[-1]["y"] - start["y"]
    n = math.hypot(ax, ay)
    if n <= 0.0:
        return None
    nx, ny = -ay / n, ax / n  # the axis's left normal
    import numpy as np

    xy = np.array([p[:2] for p in pts], dtype=float)
    # every pose's two rays at once (~2 numpy calls per cycle of a run otherwise)
    dls = _ray_hits_batch(xy[:, 0], xy[:, 1], nx, ny, segs).tolist()
    drs = _ray_hits_batch(xy[:, 0], xy[:, 1], -nx, -ny, segs).tolist()
    along = ((xy[:, 0] - start["x"]) * ax / n + (xy[:, 1] - start["y"]) * ay / n).tolist()
    return [(s, 0.5 * (dr - dl)) for s, dl, dr in zip(along, dls, drs, strict=True)
            if dl <= CENTRING_RAY_M and dr <= CENTRING_RAY_M]


def rms_measured_angular_accel(records: Iterable[dict[str, Any]]) -> float | None:
    """RMS of the measured Δω/Δt (rad/s^2): omega from the SIP (cycle ``vel[1]``), Δt floored
    at :data:`MIN_DT_S` as for the commanded figure."""
    cycles = [r for r in records if r.get("type") == "cycle" and r.get("vel")]
    ts = [float(c["t"]) for c in cycles]
    ws = [float(c["vel"][1]) for c in cycles]
    dw, _ = derivatives(ts, ws, MIN_DT_S)
    return _rms(dw)


def sign_reversals_per_min(
    ts: Sequence[float], ws: Sequence[float], deadband: float = OMEGA_DEADBAND_RAD_S
) -> float | None:
    """How often omega (rad/s) changes sign, per minute of ``ts`` (s): values within
    ``deadband`` of 0 are skipped, so +,0,+ is none and +,0,- is one. None for a run under 1 s."""
    if len(ts) < 2 or ts[-1] - ts[0] < 1.0:
        return None
    n, last = 0, 0
    for w in ws:
        s = 1 if w > deadband else -1 if w < -deadband else 0
        if s and last and s != last:
            n += 1
        if s:
            last = s
    return n * 60.0 / (ts[-1] - ts[0])


def cmd_sign_reversals_per_min(records: Iterable[dict[str, Any]]) -> float | None:
    """:func:`sign_reversals_per_min` of the commanded omega (cycle ``cmd[1]``)."""
    cycles = [r for r in records if r.get("type") == "cycle"]
    return sign_reversals_per_min([float(c["t"]) for c in cycles],
                                  [float(c["cmd"][1]) for c in cycles])


def time_ratio(time_s: float | None, shortest_path_m: float | None,
               max_speed_m_s: float) -> float | None:
    """Time (s) over the time of the shortest path at full speed (shortest / max speed)."""
    if time_s is None or not shortest_path_m or max_speed_m_s <= 0:
        return None
    return time_s / (shortest_path_m / max_speed_m_s)


def path_ratio(path_m: float | None, shortest_path_m: float | None) -> float | None:
    """Path length (m) over the shortest footprint-feasible path (m)."""
    if path_m is None or not shortest_path_m:
        return None
    return path_m / shortest_path_m
