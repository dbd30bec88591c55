"""Seeded world families for ``navfusion worlds`` and ``navfusion sweep`` (docs/worlds.md).

``families`` draws layouts, ``grid`` checks a passage for the robot's footprint and measures the
shortest path, ``generate`` writes world + mission files.
"""

from navfusion.worldgen.families import FAMILIES, Layout
from navfusion.worldgen.generate import Generated, draw, generate
from navfusion.worldgen.grid import PathCheck, check_passage

__all__ = ["FAMILIES", "Generated", "Layout", "PathCheck", "check_passage", "draw", "generate"]
