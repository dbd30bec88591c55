"""A sheet of generated worlds (matplotlib, the ``plot`` extra): walls, boxes, circles, start
with heading, goal, and the shortest footprint path the check found (``navfusion worlds
--picture``; docs/worlds.png)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

from navfusion.worldgen.generate import Generated


def world_sheet(worlds: Sequence[Generated], path: str | Path, cols: int = 4) -> None:
    """Draw ``worlds`` side by side into the PNG ``path``."""
    from navfusion.plot import PlotUnavailable

    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError as exc:
        raise PlotUnavailable("the picture needs matplotlib: pip install 'navfusion[plot]'") \
            from exc
    cols = max(1, min(cols, len(worlds)))
    rows = math.ceil(len(worlds) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.0 * cols, 3.4 * rows), squeeze=False)
    for ax in axes.flat:
        ax.set_axis_off()
    for ax, g in zip(axes.flat, worlds, strict=False):
        lay = g.layout
        for x1, y1, x2, y2 in lay.segments():
            ax.plot([x1, x2], [y1, y2], color="0.15", lw=1.2)
        for cx, cy, r in lay.circles:
            ax.add_patch(plt.Circle((cx, cy), r, color="0.45"))
        pts = g.check.points
        ax.plot([p[0] for p in pts], [p[1] for p in pts], "--", color="tab:blue", lw=1,
                label=f"shortest {g.check.length_m:.1f} m")
        sx, sy, sh = lay.start
        ax.plot(sx, sy, "o", color="tab:green", ms=6)
        ax.arrow(sx, sy, 0.6 * math.cos(math.radians(sh)), 0.6 * math.sin(math.radians(sh)),
                 width=0.04, color="tab:green")
        ax.plot(*lay.goal, "*", color="tab:orange", ms=12)
        ax.set_title(f"{g.name}: {lay.notes}", fontsize=7)
        ax.set_aspect("equal")
        ax.set_axis_on()
        ax.tick_params(labelsize=7)
        ax.legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)
