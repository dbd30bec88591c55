"""Localisation error of a run from its log: the pose the loop used against the true pose.

Pure functions of cycle records (``pose`` and, in simulation, ``true_pose``: [x, y, theta] in
m and rad). With ``localise: mcl`` the ``pose`` is the filter's estimate; with odometry it is
the start pose composed with odometry, so the same figures say how far dead reckoning drifted.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Any

LOCALISATION_KEYS = ("pose_error_mean_m", "pose_error_max_m", "heading_error_mean_rad",
                     "heading_error_max_rad")
"""The summary's localisation figures (m, rad); None when no cycle has a true pose."""


def localisation_error(cycles: Iterable[dict[str, Any]]) -> dict[str, float | None]:
    """Mean and max of the position error (m) and of the absolute heading error (rad) over the
    cycles that have both ``pose`` and ``true_pose``; every value None if none has."""
    pos: list[float] = []
    head: list[float] = []
    for c in cycles:
        p, t = c.get("pose"), c.get("true_pose")
        if not p or not t:
            continue
        pos.append(math.hypot(p[0] - t[0], p[1] - t[1]))
        head.append(abs(math.remainder(p[2] - t[2], math.tau)))
    if not pos:
        return dict.fromkeys(LOCALISATION_KEYS)
    return {"pose_error_mean_m": sum(pos) / len(pos), "pose_error_max_m": max(pos),
            "heading_error_mean_rad": sum(head) / len(head), "heading_error_max_rad": max(head)}
