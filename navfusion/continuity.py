"""Pose continuity across a reconnect: pure functions, no I/O.

P2OS (and the mock, and MobileSim) reset odometry to (0, 0, 0) at OPEN, so after a link loss
and a reconnect the robot's counters start again from zero wherever it is. Composing them with
the mission's start pose would teleport the robot back to the start (issue 13: a run steered to
a shifted goal and reported ``goal_reached`` 2.2 m past it). Instead the first SIP of the new
connection is placed at the last pose known before the loss (:func:`reanchor`), and the motion
nobody saw in between is bounded (:func:`gap_uncertainty`): the runner logs that bound and
aborts when it is more than the goal tolerance, so a success is never claimed on a guess.

Units: m, rad, s, m/s, rad/s, m/s², rad/s².
"""

from __future__ import annotations

import math

from p2dx.conventions import wrap_angle


def reanchor(
    last: tuple[float, float, float], raw: tuple[float, float, float]
) -> tuple[float, float, float]:
    """The odometry origin (x0 m, y0 m, th0 rad, world frame) that puts the new connection's
    odometry ``raw`` (x, y, theta) at the last known world pose ``last`` (x, y, theta).

    ``origin ⊕ raw == last``: composing later odometry with the returned origin continues the
    path without a jump."""
    th0 = wrap_angle(last[2] - raw[2])
    c, s = math.cos(th0), math.sin(th0)
    return (last[0] - (c * raw[0] - s * raw[1]), last[1] - (s * raw[0] + c * raw[1]), th0)


def gap_motion_s(deadman_s: float | None, link_timeout_s: float, watchdog_s: float,
                 sip_cycle_s: float) -> float:
    """The longest time (s) the robot may have kept its last speed after the last SIP seen.

    The client stops a held velocity ``deadman_s`` after the last command (or, with the dead-man
    off, at the link timeout); if the commands did not get through either, the firmware
    watchdog stops the robot ``watchdog_s`` after the last one that did. The SIP itself was up
    to one cycle old."""
    stop_s = deadman_s if deadman_s is not None else link_timeout_s
    return stop_s + watchdog_s + sip_cycle_s


def gap_uncertainty(
    v: float, omega: float, motion_s: float, decel: float, rot_decel: float
) -> tuple[float, float]:
    """Bounds on the unseen displacement (m) and turn (rad) of a robot last seen at speed ``v``
    (m/s) and turn rate ``omega`` (rad/s, use the larger of measured and commanded), moving
    for at most ``motion_s`` (s) and then braking at ``decel`` (m/s²) / ``rot_decel``
    (rad/s²)."""
    sv, sw = abs(v), abs(omega)
    pos = sv * motion_s + (sv * sv / (2.0 * decel) if decel > 0 else 0.0)
    ang = sw * motion_s + (sw * sw / (2.0 * rot_decel) if rot_decel > 0 else 0.0)
    return pos, ang


def position_bound_at(pos_m: float, heading_rad: float, distance_m: float) -> float:
    """How far off (m) a point ``distance_m`` ahead can be, given a position uncertainty
    ``pos_m`` and a heading uncertainty ``heading_rad`` (the chord of the heading error, at
    most the full distance twice)."""
    turn = min(abs(heading_rad), math.pi)
    return pos_m + 2.0 * distance_m * math.sin(turn / 2.0)
