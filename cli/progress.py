"""The run / sim progress line: what it says, in human units, and how it fits a terminal.

Pure formatting (no I/O): :func:`progress_line` turns the runner's per-cycle progress dict
(SI: m, m/s, rad/s) into one line with the turn rate in deg/s; given a terminal width it drops
the least useful part (the information shares) first and never returns a line that would wrap.
"""

from __future__ import annotations

import math
import shutil
from typing import Any

MIN_SHARE = 0.05
"""Controllers with a smaller share of the information on omega are not listed."""


def progress_line(p: dict[str, Any], width: int | None = None) -> str:
    """The progress line of one cycle; ``width`` (columns) bounds it to ``width - 1``
    characters (a line exactly as wide as the terminal wraps on some of them)."""
    core = (f"t {p['t']:6.1f} s  goal {p['waypoint'] + 1}/{p['waypoints']}  "
            f"dist {p['distance_m']:6.2f} m  v {p['v']:+.2f} m/s  "
            f"w {math.degrees(p['omega']):+6.1f} deg/s")
    shares = ", ".join(f"{n} {s * 100:.0f}%" for n, s in p["shares"].items() if s >= MIN_SHARE)
    line = f"{core}  info(w): {shares or 'none'}"
    if width is None:
        return line
    room = max(10, width - 1)
    if len(line) <= room:
        return line
    return core if len(core) <= room else core[: room - 1] + "…"


def terminal_width() -> int:
    """Columns of the terminal (80 if unknown)."""
    return shutil.get_terminal_size((80, 24)).columns


__all__ = ["progress_line", "terminal_width"]
