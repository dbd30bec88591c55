"""The localisation layer of a run's plot: odometry path, estimate path and uncertainty
ellipses (docs/localisation.md). :func:`uncertainty_ellipses` is pure (testable without
matplotlib); :func:`draw_localisation` draws onto a matplotlib axes.

Units: m, rad in the log; the ellipses' angles are in degrees (matplotlib's convention).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

ELLIPSE_EVERY_M = 1.0
"""Distance (m) along the estimate path between two uncertainty ellipses."""

ELLIPSE_SIGMAS = 2.0
"""Half-axes of an ellipse in position stds: about 86 % of the probability in 2-D."""


def uncertainty_ellipses(cycles: Sequence[dict[str, Any]], every_m: float = ELLIPSE_EVERY_M,
                         sigmas: float = ELLIPSE_SIGMAS) -> list[tuple[float, float, float,
                                                                      float, float]]:
    """(x, y, width, height, angle_deg) of the position covariance (``pose_cov``'s x-y block,
    m²) at the first cycle and then every ``every_m`` (m) along the ``pose`` path; width and
    height are full axes (2 x ``sigmas`` stds, m)."""
    out: list[tuple[float, float, float, float, float]] = []
    last: tuple[float, float] | None = None
    for c in cycles:
        p, cov = c.get("pose"), c.get("pose_cov")
        if not p or not cov:
            continue
        if last is not None and math.hypot(p[0] - last[0], p[1] - last[1]) < every_m:
            continue
        vals, vecs = np.linalg.eigh(np.asarray(cov, float)[:2, :2])
        vals = np.clip(vals, 0.0, None)
        angle = math.degrees(math.atan2(vecs[1, 1], vecs[0, 1]))  # the larger axis
        out.append((float(p[0]), float(p[1]), 2 * sigmas * math.sqrt(vals[1]),
                    2 * sigmas * math.sqrt(vals[0]), angle))
        last = (p[0], p[1])
    return out


def draw_localisation(ax: Any, cycles: Sequence[dict[str, Any]]) -> bool:
    """Draw the odometry path (``odom_pose``), the estimate path (``pose``) and its ellipses;
    False (nothing drawn) for a log without localisation (no ``odom_pose``)."""
    from matplotlib.patches import Ellipse

    odo = [c["odom_pose"] for c in cycles if c.get("odom_pose")]
    if not odo:
        return False
    est = [c["pose"] for c in cycles if c.get("pose")]
    ax.plot([p[0] for p in odo], [p[1] for p in odo], color="k", lw=1.0, ls="--",
            label="odometry", zorder=4)
    ax.plot([p[0] for p in est], [p[1] for p in est], color="tab:green", lw=1.2,
            label="MCL estimate", zorder=4)
    for k, (x, y, w, h, a) in enumerate(uncertainty_ellipses(cycles)):
        ax.add_patch(Ellipse((x, y), w, h, angle=a, fill=False, color="tab:green", lw=0.8,
                             label=f"estimate {ELLIPSE_SIGMAS:g} sigma" if k == 0 else None,
                             zorder=4))
    return True
