"""The map layer of the run picture (docs/maps.md): the point cloud, forbidden lines and areas,
named places and the global planner's paths, drawn under the robot's path. Reads only the log
(the header's ``world_geometry.map``, the ``plan`` / ``replan`` events); matplotlib is imported
by the caller (:mod:`navfusion.plot`)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

PLACE_MARKERS = {"RobotHome": "h", "Dock": "s", "Goal": "D", "GoalWithHeading": "D"}
"""Marker per place kind."""


def draw_map(ax: Any, geo: dict[str, Any], events: Sequence[dict[str, Any]]) -> int:
    """Draw the map of ``geo`` (a log header's ``world_geometry``) on ``ax`` (m); returns how
    many of ``geo["circles"]`` it drew (the point cloud, first in the list), 0 without a map."""
    m = geo.get("map")
    if not isinstance(m, dict):
        return 0
    from matplotlib.patches import Polygon

    n = int(m.get("points") or 0)
    cloud = (geo.get("circles") or [])[:n]
    if cloud:
        ax.scatter([c[0] for c in cloud], [c[1] for c in cloud], s=1.5, color="0.25",
                   marker="s", lw=0, label="map points", zorder=1)
    for k, a in enumerate(m.get("forbidden_areas") or []):
        ax.add_patch(Polygon(a, closed=True, facecolor="tab:red", alpha=0.15, hatch="//",
                             edgecolor="tab:red", label="forbidden" if k == 0 else None,
                             zorder=1))
    for k, (x1, y1, x2, y2) in enumerate(m.get("forbidden_lines") or []):
        ax.plot([x1, x2], [y1, y2], color="tab:red", lw=2.0, ls=(0, (3, 2)),
                label="forbidden" if k == 0 and not m.get("forbidden_areas") else None,
                zorder=1)
    for p in m.get("places") or []:
        ax.plot([p["x"]], [p["y"]], marker=PLACE_MARKERS.get(p["kind"], "o"), ms=5,
                color="tab:purple", ls="none", zorder=2)
        ax.annotate(p["name"], (p["x"], p["y"]), textcoords="offset points", xytext=(4, 4),
                    fontsize=7, color="tab:purple", zorder=2)
    first = True
    for e in events:
        if e.get("kind") in ("plan", "replan") and e.get("path"):
            path = e["path"]
            ax.plot([q[0] for q in path], [q[1] for q in path], color="tab:purple", lw=1.0,
                    ls=":" if e["kind"] == "replan" else "--", alpha=0.8,
                    label="planned path" if first else None, zorder=2)
            first = False
    return n
