"""Centring the planner's aim in a tight passage, on the safety filter's own echo points
(m; pure numpy, no I/O; docs/planner.md "Centring in a tight passage").

The plan lives on a 0.2 m grid grown from a 0.1 m sonar map whose oblique walls leave faint
evidence up to 0.15 m in front of their surface, so a path through a gap between a box and a
wall may run 0.1 m off the gap's middle. The safety filter (docs/safety.md) admits a motion
only if the footprint keeps ``margin + slack`` from every remembered echo point; in a gap of
0.89 m that leaves a few centimetres of play a side, and 0.1 m off the middle it admits no
forward speed at all. The points the filter judges by are the better guide here: this module
takes them (an :class:`~navfusion.safety.echoes.EchoMemory` fed like the filter's) and, where
the free interval across the robot's line to the carrot is narrower than ``width_m``, moves
the aim onto that interval's middle.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np


class Lane(NamedTuple):
    """The free interval across the line from the robot to the carrot (m): its bounds
    ``left`` and ``right`` (signed offsets along the line's left normal, each echo point
    grown by its slack), and ``along``, how far ahead its binding points lie."""

    left: float
    right: float
    along: float

    @property
    def width(self) -> float:
        """Free width (m) between the grown points."""
        return self.left - self.right

    @property
    def middle(self) -> float:
        """Offset (m, left positive) of the interval's middle from the line."""
        return 0.5 * (self.left + self.right)


def lane(xy: np.ndarray, slack: np.ndarray, x: float, y: float, aim: tuple[float, float],
         reach_m: float, width_m: float) -> Lane | None:
    """The free interval across the line from the robot (x, y) toward ``aim`` (m), between
    the echo points ``xy`` ((n, 2) m, odometry frame) lying 0 to ``reach_m`` ahead and within
    ``width_m`` of the line on either side, each grown by its ``slack`` (n,) (m). None when
    one side has no such point (nothing to centre between) or the aim is on the robot."""
    dx, dy = aim[0] - x, aim[1] - y
    dist = math.hypot(dx, dy)
    if dist < 1e-6 or len(xy) == 0:
        return None
    ux, uy = dx / dist, dy / dist
    px = xy[:, 0] - x
    py = xy[:, 1] - y
    along = px * ux + py * uy
    across = py * ux - px * uy  # left of the line positive
    near = (along >= 0.0) & (along <= reach_m) & (np.abs(across) <= width_m)
    left = near & (across > 0.0)
    right = near & (across <= 0.0)
    if not left.any() or not right.any():
        return None
    lo = across - slack
    hi = across + slack
    il = np.flatnonzero(left)[int(np.argmin(lo[left]))]
    ir = np.flatnonzero(right)[int(np.argmax(hi[right]))]
    return Lane(float(lo[il]), float(hi[ir]), float(0.5 * (along[il] + along[ir])))


def centred_aim(ln: Lane | None, x: float, y: float, aim: tuple[float, float], *,
                width_m: float, min_width_m: float, min_ahead_m: float,
                max_shift_m: float) -> tuple[float, float] | None:
    """The aim (m) moved onto the middle of a tight passage, or None to keep ``aim``.

    The passage ``ln`` is :func:`lane` from the robot (x, y) toward ``aim``. It is centred
    when it is tight, narrower than ``width_m`` (m, between the slack-grown points), yet a
    passage: at least ``min_width_m`` wide (the body's width: narrower, the filter admits
    nothing through it, and the interval is an obstacle ahead or the arcs' phantoms, not a
    gap), with the robot's line to ``aim`` inside it (the gap the plan chose) and its middle
    within ``max_shift_m`` (m) of that line. The new aim lies on the line through the
    passage's middle parallel to the robot's line to ``aim``, at the passage's distance ahead
    but at least ``min_ahead_m`` (m): from afar the robot heads for the middle, in the
    passage it follows the middle line."""
    if ln is None or not min_width_m <= ln.width < width_m:
        return None
    m = ln.middle
    if not ln.right < 0.0 < ln.left or abs(m) > max_shift_m:
        return None
    dx, dy = aim[0] - x, aim[1] - y
    dist = math.hypot(dx, dy)
    ux, uy = dx / dist, dy / dist
    ahead = max(ln.along, min_ahead_m)
    return x + ahead * ux - m * uy, y + ahead * uy + m * ux
